"""The cells of a config: plain, picklable descriptions, each runnable on its own."""

import json
import pickle
import subprocess
import sys

from coloc_fg.config import load_config
from coloc_fg.experiment import CellKind, plan, run_cell

TINY = ["calibration.compare=[paper]", "calibration.duration_s=20",
        "scenarios=[{name: patrol, repetitions: 1, duration_s: 30, runs: 2}]",
        "strategies=[{name: one_time}, {name: threshold}]"]


def test_plan_lists_every_cell_in_order():
    cfg = load_config(None, ["seeds=[0, 1]", "scenarios.3.runs=2"])
    cells = plan(cfg)
    assert [(c.name, c.seed, c.run) for c in cells][:5] == [
        ("line", 0, 0), ("patrol", 0, 0), ("circle", 0, 0), ("multi_user", 0, 0),
        ("multi_user", 0, 1)]
    assert len(cells) == 2 * (1 + 1 + 1 + 2)
    assert [c.run_id for c in cells if c.name == "multi_user"] == [0, 1, 2, 3]
    assert [c.name for c in cells if c.figure] == ["line", "patrol", "circle", "multi_user"]
    assert len({c.key for c in cells}) == len(cells)
    assert all(c.kind == CellKind.SIMULATED for c in cells)


def test_a_cell_is_plain_data_and_its_key_is_its_description():
    a = plan(load_config(None, TINY))[0]
    b = plan(load_config(None, TINY))[0]
    json.dumps(a.config)  # plain data
    assert a.key == b.key and len(a.key) == 16
    other = plan(load_config(None, [*TINY, "mocap.latency_ms=50"]))[0]
    assert other.key != a.key


def test_a_cell_runs_alone_in_another_process_with_the_same_result(tmp_path):
    cell = plan(load_config(None, TINY))[1]
    (tmp_path / "cell.pkl").write_bytes(pickle.dumps(cell))
    code = ("import pickle, sys\n"
            "from coloc_fg.experiment import run_cell\n"
            "cell = pickle.load(open(sys.argv[1], 'rb'))\n"
            "pickle.dump(run_cell(cell), open(sys.argv[2], 'wb'))\n")
    subprocess.run([sys.executable, "-c", code, str(tmp_path / "cell.pkl"),
                    str(tmp_path / "result.pkl")], check=True, timeout=300)
    there = pickle.loads((tmp_path / "result.pkl").read_bytes())
    here = run_cell(cell)
    assert there.key == here.key == cell.key
    # as text, so that a NaN equals a NaN
    assert list(map(repr, there.rows)) == list(map(repr, here.rows)) and len(here.rows) > 10
    assert list(map(repr, there.calibration_rows)) == list(map(repr, here.calibration_rows))
