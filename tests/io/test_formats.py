"""Round trips, malformed inputs (one clear error each) and fuzzing of every reader."""

import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coloc_fg import geometry as geo
from coloc_fg.errors import FormatError
from coloc_fg.io import read_trajectory, readers
from coloc_fg.io._text import MAX_POSITION_M, MAX_STAMP_S
from coloc_fg.io.biglog import HEADER, BigLog, read_biglog, write_biglog
from coloc_fg.io.qtm_tsv import write_qtm_tsv
from coloc_fg.trajectory import Trajectory

from ..conftest import random_trajectory


def _biglog(n=50):
    traj = random_trajectory(1, n=n)
    poses = {s: np.array(random_trajectory(i, n=n).poses) for i, s in enumerate(
        ("Mocap", "Cam", "RController", "LController"))}
    valid = {s: np.ones(n, bool) for s in poses}
    valid["Mocap"][[1, 3]] = False
    poses["Mocap"][[1, 3]] = np.eye(4)
    return BigLog(traj.stamps, poses, valid)


def test_biglog_round_trip_keeps_invalid_samples_invalid(tmp_path):
    log = _biglog()
    path = tmp_path / "log.csv"
    write_biglog(path, log)
    assert path.read_text().splitlines()[0] == ";".join(HEADER)
    back = read_biglog(path)
    for s in log.poses:
        np.testing.assert_array_equal(back.valid[s], log.valid[s])
        np.testing.assert_allclose(back.poses[s][log.valid[s]], log.poses[s][log.valid[s]],
                                   atol=1e-12)
    mocap = read_trajectory(path, "biglog:mocap")
    assert len(mocap) == 48 and mocap.child == "mocap"
    assert read_trajectory(path, "biglog:rcontroller").parent == "origin"
    with pytest.raises(FormatError, match="unknown stream 'hand'"):
        read_trajectory(path, "biglog:hand")


def test_biglog_calibration_log_has_15_columns(tmp_path):
    log = _biglog()
    small = BigLog(log.stamps, {k: log.poses[k] for k in ("Mocap", "Cam")},
                   {k: log.valid[k] for k in ("Mocap", "Cam")})
    path = tmp_path / "calib.csv"
    write_biglog(path, small)
    assert len(path.read_text().splitlines()[0].split(";")) == 15
    assert len(read_trajectory(path, "biglog:camera")) == 50
    with pytest.raises(FormatError, match="no RController columns"):
        read_trajectory(path, "biglog:rcontroller")


def test_biglog_unity_conversion_known_case(tmp_path):
    path = tmp_path / "one.csv"
    row = ["0.01"] + ["1", "2", "3", "0", "0", "0", "1"] * 4
    path.write_text(";".join(HEADER) + "\n" + ";".join(row) + "\n")
    cam = read_trajectory(path, "biglog")
    np.testing.assert_allclose(cam.positions[0], [3.0, -1.0, 2.0])


def test_qtm_tsv_round_trip_and_body_choice(tmp_path):
    head = random_trajectory(2, n=30, child="Head")
    hand = random_trajectory(3, n=30, child="Hand")
    path = tmp_path / "six.tsv"
    write_qtm_tsv(path, {"Head": head, "Hand": hand}, 100.0)
    back = read_trajectory(path, "qtm-tsv:Hand")
    np.testing.assert_allclose(back.poses, hand.poses, atol=1e-5)
    assert back.child == "Hand"
    with pytest.raises(FormatError, match="2 bodies .*choose one"):
        read_trajectory(path, "qtm-tsv")
    with pytest.raises(FormatError, match="no body 'Foot'; bodies: Head, Hand"):
        read_trajectory(path, "qtm-tsv:Foot")


def test_qtm_tsv_untracked_frames_are_dropped(tmp_path):
    traj = random_trajectory(4, n=20, child="B")
    path = tmp_path / "gap.tsv"
    write_qtm_tsv(path, {"B": traj}, 100.0)
    lines = path.read_text().splitlines()
    k = next(i for i, l_ in enumerate(lines) if l_.startswith("Frame\t")) + 5
    fields = lines[k].split("\t")
    lines[k] = "\t".join(fields[:2] + ["NaN"] * 16)
    path.write_text("\n".join(lines) + "\n")
    assert len(read_trajectory(path, "qtm-tsv")) == 19


@pytest.mark.parametrize(("fmt", "content", "line", "what"), [
    ("biglog", "Time;MocapX\n", 1, "header column 3"),
    ("biglog", ";".join(HEADER) + "\n0;1;2\n", 2, "3 fields; expected 29"),
    ("quest-raw", "1,2,3\n" * 3, 1, "3 fields; expected 16"),
    ("quest-raw", "x" + ",0" * 15 + "\n" + "1,2" + ",0" * 14 + "\n", 1, "integers"),
    ("optitrack-csv", "t_a,x_a,y_a\n0,1,2\n", 1, "no column for z, qx"),
    ("unity-csv", "t,x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,0,1\n1,0,0,0,0,0,0,1\n0.5,0,0,0,0,0,0,1\n",
     4, "earlier than the previous"),
    ("qtm-tsv", "NO_OF_FRAMES\t1\nFrame\tTime\n", None, "no BODY_NAMES"),
])
def test_malformed_files_name_file_line_and_expectation(tmp_path, fmt, content, line, what):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    with pytest.raises(FormatError) as info:
        read_trajectory(path, fmt)
    prefix = f"{path}:{line}: " if line else f"{path}: "
    assert str(info.value).startswith(prefix), str(info.value)
    assert what in str(info.value)


def test_a_cut_row_in_the_middle_is_an_error_not_a_warning(tmp_path):
    good = ",".join(["638423096965740160", "638423060965740250", "2024", "1", "31", "13", "54",
                     "56", "574", "0", "1.7", "0", "0", "0", "0", "1"])
    path = tmp_path / "q.txt"
    path.write_text(good + "\n" + good[:20] + "\n" + good.replace("574", "590") + "\n")
    with pytest.raises(FormatError, match=r"q.txt:2: 2 fields"):
        read_trajectory(path, "quest-raw")


def _quest_row(ticks_b: int, qw: str = "0.9998578") -> str:
    return ",".join(["638423096965740160", str(ticks_b), "2024", "1", "31", "13", "54", "56",
                     "574", "0.1", "1.7", "0.2", "0.0", "0.0", "-0.01686312", qw])


@pytest.mark.parametrize(("tail", "end"), [("0.", ""), ("0.99", ""), ("", "")])
def test_a_quest_log_without_a_line_end_drops_its_last_row(tmp_path, tail, end):
    """Regression: the last row cut to '...,-0.01686312,0.' has 16 fields and parsed, as a
    pose about 177 degrees off; a file that does not end with a line end has a cut last row,
    whatever its field count."""
    rows = [_quest_row(638423060965740250 + 138889 * k) for k in range(4)]
    cut = _quest_row(638423060965740250 + 138889 * 4, qw=tail)
    path = tmp_path / "q.txt"
    path.write_text("\n".join(rows) + "\n" + cut + end)
    with pytest.warns(UserWarning, match=r"q.txt:5: last row is cut off"):
        traj = read_trajectory(path, "quest-raw")
    assert len(traj) == 4
    assert np.degrees(geo.rotation_angle(traj.poses[0])) < 5.0
    path.write_text("\n".join(rows) + "\n")  # a complete file keeps every row, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(read_trajectory(path, "quest-raw")) == 4


def test_selector_on_a_format_without_one(tmp_path):
    path = tmp_path / "t.txt"
    path.write_text("0 0 0 0 0 0 0 1\n")
    with pytest.raises(FormatError, match="takes no ':' selector"):
        read_trajectory(path, "tum:foo")


# --- fuzzing ------------------------------------------------------------------------------

def _samples(tmp_path_factory):
    d = tmp_path_factory.mktemp("samples")
    out = {}
    traj = random_trajectory(5, n=6)
    from coloc_fg.io import write_trajectory

    write_trajectory(d / "t.tum", traj, "tum")
    out["tum"] = (d / "t.tum").read_bytes()
    out["euroc"] = b"#h\n" + b"".join(
        f"{1000 + i},{p[0]},{p[1]},{p[2]},1,0,0,0\n".encode() for i, p in
        enumerate(traj.positions))
    write_biglog(d / "b.csv", _biglog(6))
    out["biglog"] = (d / "b.csv").read_bytes()
    out["quest-raw"] = "\n".join(",".join(["638423096965740160", str(638423060965740250 + k),
                                            "2024", "1", "31", "13", "54", "56", "574", "0.1",
                                            "1.7", "0.2", "0", "0", "0", "1"])
                                  for k in range(6)).encode()
    out["optitrack-csv"] = b"t_o,x_o,y_o,z_o,qx_o,qy_o,qz_o,qw_o\n" + b"".join(
        f"{i / 120},0.1,0.2,0.3,0,0,0,1\n".encode() for i in range(6))
    out["unity-csv"] = out["optitrack-csv"]
    write_qtm_tsv(d / "q.tsv", {"B": traj.replace(child="B")}, 100.0)
    out["qtm-tsv"] = (d / "q.tsv").read_bytes()
    return out


@pytest.fixture(scope="module")
def samples(tmp_path_factory):
    return _samples(tmp_path_factory)


TEXT_FORMATS = ["tum", "euroc", "biglog", "quest-raw", "optitrack-csv", "unity-csv", "qtm-tsv"]


def _check(tmp_path, fmt, data: bytes):
    path = tmp_path / f"fuzz-{fmt.split(':')[0]}"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            traj = read_trajectory(path, fmt)
        except FormatError:
            return
    assert isinstance(traj, Trajectory) and len(traj) > 0
    assert np.all(np.diff(traj.stamps) >= 0) and np.all(np.isfinite(traj.poses))
    assert np.all(geo.is_rotation(traj.rotations))
    # nothing physically absurd gets through (so that no result can overflow)
    assert np.all(np.abs(traj.positions) <= MAX_POSITION_M)
    assert np.all(np.abs(traj.stamps) <= MAX_STAMP_S)


@pytest.mark.parametrize("fmt", TEXT_FORMATS + ["rosbag:/x"])
@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=600))
def test_fuzz_random_bytes(tmp_path, fmt, data):
    _check(tmp_path, fmt, data)


@pytest.mark.parametrize("fmt", TEXT_FORMATS)
@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cuts=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 12),
                               st.binary(max_size=4)), max_size=4))
def test_fuzz_mutated_valid_files(tmp_path, samples, fmt, cuts):
    data = bytearray(samples[fmt])
    for pos, length, insert in cuts:
        pos %= max(len(data), 1)
        data[pos: pos + length] = insert
    _check(tmp_path, fmt, bytes(data))


NUMBER = re.compile(rb"-?\d+(\.\d*)?(e[-+]?\d+)?", re.IGNORECASE)
SEMANTIC = st.lists(st.tuples(
    st.sampled_from(["value", "cut", "swap", "scale"]), st.integers(0, 10_000),
    st.sampled_from([b"1e308", b"-1e308", b"1e-308", b"nan", b"inf", b"-inf", b"0", b"2",
                     b"3e7", b"1e20", b"0.00001"])), min_size=1, max_size=3)


def _semantic(data: bytes, mutations) -> bytes:
    """Mutations a writer or a tired human makes: a number replaced by a huge, tiny or
    non-finite one, a line cut short, two lines swapped (stamps out of order), the last four
    numbers of a line scaled (a non-unit quaternion)."""
    lines = data.split(b"\n")
    for kind, where, value in mutations:
        k = where % len(lines)
        numbers = list(NUMBER.finditer(lines[k]))
        if kind == "value" and numbers:
            m = numbers[where % len(numbers)]
            lines[k] = lines[k][:m.start()] + value + lines[k][m.end():]
        elif kind == "cut":
            lines[k] = lines[k][: where % (len(lines[k]) + 1)]
        elif kind == "swap" and len(lines) > 2:
            j = (k + 1) % len(lines)
            lines[k], lines[j] = lines[j], lines[k]
        elif kind == "scale" and numbers:
            for m in reversed(numbers[-4:]):  # the quaternion, in every format here
                scaled = f"{float(m.group()) * 1.5!r}".encode()
                lines[k] = lines[k][:m.start()] + scaled + lines[k][m.end():]
    return b"\n".join(lines)


@pytest.mark.parametrize("fmt", TEXT_FORMATS)
@settings(max_examples=80, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutations=SEMANTIC)
def test_fuzz_semantic_mutations(tmp_path, samples, fmt, mutations):
    _check(tmp_path, fmt, _semantic(samples[fmt], mutations))


@pytest.mark.parametrize(("fmt", "line"), [("tum", 3), ("euroc", 4), ("optitrack-csv", 4),
                                           ("unity-csv", 4), ("quest-raw", 3)])
def test_a_non_unit_quaternion_is_refused_naming_its_line(tmp_path, samples, fmt, line):
    data = _semantic(samples[fmt], [("scale", line - 1, b"")])
    path = tmp_path / "q"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(FormatError, match=rf":{line}: .*(quaternion norm|position|stamp)"):
            read_trajectory(path, fmt)


def test_every_registered_reader_is_fuzzed():
    assert set(readers.names()) == {f.split(":")[0] for f in TEXT_FORMATS} | {"rosbag"}
