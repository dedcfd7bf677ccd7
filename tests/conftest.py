"""Shared fixtures: the real data folder (skipped with a reason when absent) and helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from coloc_fg import geometry as geo
from coloc_fg.trajectory import Trajectory

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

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
