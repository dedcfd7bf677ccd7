"""Shared fixtures: the real data folder (skipped with a reason when absent) and helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from coloc_fg import geometry as geo
from coloc_fg.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"

#: the test files that take longest (over 30 s each on 2 cores; ``--durations``), heaviest
#: first: each of pytest-xdist's workers takes a whole file, the next in line when it is
#: nearly done, so that these go first (``--no-loadscope-reorder``, pyproject.toml) and the
#: short files even out the end; by file count, its default, the one-test files (the golden
#: run's 100 s) came last, and one worker ran on alone
HEAVY_FIRST = [
    "tests/experiment/test_aruco.py", "tests/test_calibrate_cli.py",
    "tests/backends/test_corner_factors.py", "tests/experiment/test_golden.py",
    "tests/backends/test_contract.py", "tests/experiment/test_recordings.py",
    "tests/experiment/test_aruco_room_cameras.py", "tests/backends/test_room_corner_factors.py",
    "tests/aruco/test_corner_calibration.py", "tests/calibration/test_covariance.py",
    "tests/calibration/test_noise.py", "tests/experiment/test_run.py", "tests/test_sweep.py",
    "tests/calibration/test_graph.py", "tests/strategies/test_smoothed.py",
    "tests/test_experiment_scripts.py", "tests/backends/test_adaptive.py",
]


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files of :data:`HEAVY_FIRST` first, in its order; every test file's own order
    kept (a stable sort)."""
    missing = [f for f in HEAVY_FIRST if not (ROOT / f).is_file()]
    if missing:
        raise pytest.UsageError(f"tests/conftest.py: HEAVY_FIRST names {', '.join(missing)}, "
                                "which is not there (renamed? update the list)")
    rank = {ROOT / f: i for i, f in enumerate(HEAVY_FIRST)}
    items.sort(key=lambda item: rank.get(Path(item.path).resolve(), len(rank)))


# the property tests draw the same examples on every run, here and in CI, as every random
# generator of the tests is seeded (a new finding then comes from a new test, not from luck)
settings.register_profile("seeded", derandomize=True)
settings.load_profile("seeded")


def data_file(*parts: str) -> Path:
    """A file of ../shared/data, or skip the test saying which one is missing."""
    path = DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not available: {path} (expected beside the project in "
                    "../shared/data)")
    return path


def random_poses(rng: np.random.Generator, n: int, spread: float = 2.0) -> np.ndarray:
    rot = geo.exp(np.column_stack([rng.normal(0, 1.0, (n, 3)), np.zeros((n, 3))]))[:, :3, :3]
    return geo.make_pose(rot, rng.normal(0, spread, (n, 3)))


def random_trajectory(seed: int = 0, n: int = 200, rate: float = 100.0,
                      parent: str = "world", child: str = "body") -> Trajectory:
    """A smooth random trajectory: sinusoidal positions and rotations."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate
    freqs = rng.uniform(0.1, 1.0, 6)
    phases = rng.uniform(0, 2 * np.pi, 6)
    xi = np.sin(2 * np.pi * freqs * t[:, None] + phases) * [0.5, 0.4, 1.2, 2.0, 1.5, 0.3]
    return Trajectory(t, geo.exp(xi), parent, child)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
