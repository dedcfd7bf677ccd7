"""What a marker measurement rests on: the corners its image saw, for factors on them.

A pose from markers (a PnP) sums up the corners one image saw; a corner reprojection factor
uses the corners themselves (:mod:`coloc_fg.backends.corner_factors`). :class:`Corners` holds
them for a stream of observations: for each observation, the known world points of the
corners its pose rests on and where the camera saw them, undistorted onto the camera's
normalised image plane (OpenCV's camera axes: x right, y down, z forward; a point ``p`` in
the camera frame is seen at ``p[:2] / p[2]``), with the camera's focal lengths, so that a
residual on that plane times the focal length is in pixels. The rows are stored flat (an
observation's corners are ``offsets[k]:offsets[k + 1]``); an observation without a pose has
none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .geometry import FloatArray


@dataclass(frozen=True)
class CornerView:
    """The corners of one image: ``world_xyz`` (K, 3) [m] seen at ``normalised`` (K, 2)."""

    world_xyz: FloatArray
    normalised: FloatArray
    focal_px: FloatArray  #: (2,) fx, fy: pixels per unit of the normalised plane


@dataclass(frozen=True)
class Corners:
    """The corners of a stream's observations (see the module docstring)."""

    offsets: np.ndarray  #: (N + 1,) observation k's corners are offsets[k]:offsets[k + 1]
    world_xyz: FloatArray  #: (M, 3) [m]
    normalised: FloatArray  #: (M, 2)
    focal_px: FloatArray  #: (2,) fx, fy [px]

    def __post_init__(self) -> None:
        off = np.asarray(self.offsets, dtype=np.int64)
        xyz = np.asarray(self.world_xyz, dtype=float)
        uv = np.asarray(self.normalised, dtype=float)
        f = np.asarray(self.focal_px, dtype=float)
        if off.ndim != 1 or off.size < 1 or off[0] != 0 or np.any(np.diff(off) < 0):
            raise ValueError("Corners.offsets: expected (N + 1,) non-decreasing from 0")
        if xyz.shape != (off[-1], 3) or uv.shape != (off[-1], 2):
            raise ValueError(f"Corners: expected ({off[-1]}, 3) world points and "
                             f"({off[-1]}, 2) image points, got {xyz.shape} and {uv.shape}")
        if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(uv))):
            raise ValueError("Corners: points must be finite")
        if f.shape != (2,) or not np.all(f > 0):
            raise ValueError(f"Corners.focal_px: expected (fx, fy) > 0, got {f.tolist()}")
        for name, value in (("offsets", off), ("world_xyz", xyz), ("normalised", uv),
                            ("focal_px", f)):
            object.__setattr__(self, name, value)

    @classmethod
    def from_images(cls, images: Sequence[tuple[FloatArray, FloatArray] | None],
                    focal_px: FloatArray) -> Corners:
        """From each observation's ``(world_xyz, normalised)``, or None where it has none."""
        rows = [im for im in images if im is not None]
        counts = [0 if im is None else len(im[0]) for im in images]
        xyz = np.concatenate([r[0] for r in rows]) if rows else np.zeros((0, 3))
        uv = np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, 2))
        return cls(np.concatenate([[0], np.cumsum(counts)]), xyz, uv, focal_px)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def view(self, k: int) -> CornerView | None:
        """Observation ``k``'s corners (None if it has none)."""
        a, b = self.offsets[k], self.offsets[k + 1]
        if a == b:
            return None
        return CornerView(self.world_xyz[a:b], self.normalised[a:b], self.focal_px)

    def take(self, index: np.ndarray | slice) -> Corners:
        """The observations ``index`` picks (a slice, a mask or indices), in its order."""
        rows = np.arange(len(self))[index]
        counts = self.offsets[rows + 1] - self.offsets[rows]
        offsets = np.concatenate([[0], np.cumsum(counts)])
        # each picked row's corners: its own start, then one after another
        picked = np.arange(offsets[-1]) + np.repeat(self.offsets[rows] - offsets[:-1], counts)
        return Corners(offsets, self.world_xyz[picked], self.normalised[picked], self.focal_px)
