import numpy as np
import pytest

from coloc_fg.errors import FormatError, RegistryError
from coloc_fg.io import read_trajectory, readers, write_trajectory

from ..conftest import data_file, random_trajectory


def test_tum_round_trip(tmp_path):
    traj = random_trajectory(3, n=40)
    path = tmp_path / "t.txt"
    write_trajectory(path, traj, "tum")
    back = read_trajectory(path, "tum", parent=traj.parent, child=traj.child)
    np.testing.assert_allclose(back.stamps, traj.stamps, atol=1e-9)
    np.testing.assert_allclose(back.poses, traj.poses, atol=1e-8)


@pytest.mark.parametrize(
    ("content", "line", "what"),
    [
        ("0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n", 2, "7 fields"),
        ("# c\n0 0 0 0 0 0 0 1\n1 0 x 0 0 0 0 1\n", 3, "field 3 ('x') is not a number"),
        ("0 0 0 0 0 0 0 0\n", 1, "quaternion [0.0, 0.0, 0.0, 0.0] is zero"),
        ("1 0 0 0 0 0 0 1\n0 0 0 0 0 0 0 1\n", 2, "earlier than the previous"),
        ("0 0 0 nan 0 0 0 1\n", 1, "not finite"),
    ],
)
def test_tum_errors_name_file_and_line(tmp_path, content, line, what):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    with pytest.raises(FormatError) as info:
        read_trajectory(path, "tum")
    assert str(info.value).startswith(f"{path}:{line}: ")
    assert what in str(info.value)


def test_missing_empty_and_binary_files(tmp_path):
    with pytest.raises(FormatError, match="no such file"):
        read_trajectory(tmp_path / "nope.txt", "tum")
    (tmp_path / "empty.txt").write_text("# only a comment\n")
    with pytest.raises(FormatError, match="no poses"):
        read_trajectory(tmp_path / "empty.txt", "tum")
    (tmp_path / "bin.txt").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(FormatError, match="not UTF-8"):
        read_trajectory(tmp_path / "bin.txt", "tum")


def test_euroc_parses_ns_and_w_first(tmp_path):
    path = tmp_path / "gt.csv"
    path.write_text("#timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z\n"
                    "1403715524907143168,1,2,3,1,0,0,0,9,9\n"
                    "1403715524912143104,1,2,3,0,0,0,1\n")
    traj = read_trajectory(path, "euroc")
    assert traj.stamps[0] == pytest.approx(1403715524.907143168, abs=1e-6)
    np.testing.assert_allclose(traj.poses[0], np.r_[np.c_[np.eye(3), [1, 2, 3]], [[0, 0, 0, 1]]])
    np.testing.assert_allclose(traj.rotations[1], np.diag([-1.0, -1.0, 1.0]), atol=1e-12)
    path.write_text("1.5,1,2,3,1,0,0,0\n")
    with pytest.raises(FormatError, match=r"gt.csv:1: stamp '1.5' is not an integer"):
        read_trajectory(path, "euroc")


def test_unknown_format_lists_known_ones():
    with pytest.raises(RegistryError, match="known: .*euroc.*tum"):
        readers.get("nope")


def test_real_files_load():
    tum = read_trajectory(data_file("tum_fr1_xyz", "freiburg1_xyz-groundtruth.txt"), "tum")
    assert len(tum) == 3000
    assert tum.stamps[0] == pytest.approx(1305031098.6659)
    est = read_trajectory(data_file("euroc_v102", "V102.txt"), "tum")
    assert len(est) == 807 and est.has_duplicate_stamps()
    gt = read_trajectory(data_file("euroc_v102", "V102_groundtruth.csv"), "euroc")
    assert len(gt) == 16702
    assert gt.rate_hz() == pytest.approx(200.0, rel=1e-3)
    np.testing.assert_allclose(gt.positions[0], [0.515356, 1.996773, 0.971104])
