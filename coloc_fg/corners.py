"""What a marker measurement rests on: the corners its image saw, for factors on them.

A pose from markers (a PnP) sums up the corners one image saw; a corner reprojection factor
uses the corners themselves (:mod:`coloc_fg.backends.corner_factors`). :class:`Corners` holds
them for a stream of observations: for each observation, the known points of the corners its
pose rests on and where a camera saw them, undistorted onto the camera's normalised image
plane (OpenCV's camera axes: x right, y down, z forward; a point ``p`` in the camera frame is
seen at ``p[:2] / p[2]``), with the camera's focal lengths, so that a residual on that plane
times the focal length is in pixels. The rows are stored flat (an observation's corners are
``offsets[k]:offsets[k + 1]``); an observation without a pose has none.

Two kinds of camera see them. A camera on the headset (the reference's body) sees markers
fixed in the room: the points are in the world. Fixed cameras in the room (``cameras``: their
``camera_T_world``, as calibrated) see markers on the headset's body: the points are in the
body's frame, and each corner names the camera (``camera``: an index into ``cameras``) that
saw it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .geometry import FloatArray


@dataclass(frozen=True)
class CornerView:
    """The corners of one image (set): ``points_xyz`` (K, 3) [m] seen at ``normalised``
    (K, 2); ``camera_T_world`` (K, 4, 4): the fixed camera that saw each, ``camera`` (K,) its
    index (None: the body's own camera saw them, the points are in the world)."""

    points_xyz: FloatArray
    normalised: FloatArray
    focal_px: FloatArray  #: (2,) fx, fy: pixels per unit of the normalised plane
    camera_T_world: FloatArray | None = None
    camera: np.ndarray | None = None


@dataclass(frozen=True)
class Corners:
    """The corners of a stream's observations (see the module docstring)."""

    offsets: np.ndarray  #: (N + 1,) observation k's corners are offsets[k]:offsets[k + 1]
    points_xyz: FloatArray  #: (M, 3) [m], in the world (or the body's frame, with cameras)
    normalised: FloatArray  #: (M, 2)
    focal_px: FloatArray  #: (2,) fx, fy [px]
    cameras: FloatArray | None = None  #: (C, 4, 4) fixed cameras' ``camera_T_world``
    camera: np.ndarray | None = None  #: (M,) which of ``cameras`` saw each corner

    def __post_init__(self) -> None:
        off = np.asarray(self.offsets, dtype=np.int64)
        xyz = np.asarray(self.points_xyz, dtype=float)
        uv = np.asarray(self.normalised, dtype=float)
        f = np.asarray(self.focal_px, dtype=float)
        if off.ndim != 1 or off.size < 1 or off[0] != 0 or np.any(np.diff(off) < 0):
            raise ValueError("Corners.offsets: expected (N + 1,) non-decreasing from 0")
        if xyz.shape != (off[-1], 3) or uv.shape != (off[-1], 2):
            raise ValueError(f"Corners: expected ({off[-1]}, 3) points and "
                             f"({off[-1]}, 2) image points, got {xyz.shape} and {uv.shape}")
        if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(uv))):
            raise ValueError("Corners: points must be finite")
        if f.shape != (2,) or not np.all(f > 0):
            raise ValueError(f"Corners.focal_px: expected (fx, fy) > 0, got {f.tolist()}")
        for name, value in (("offsets", off), ("points_xyz", xyz), ("normalised", uv),
                            ("focal_px", f)):
            object.__setattr__(self, name, value)
        if (self.cameras is None) != (self.camera is None):
            raise ValueError("Corners: cameras and camera come together (fixed cameras and "
                             "which saw each corner), or neither")
        if self.cameras is not None:
            cams = np.asarray(self.cameras, dtype=float)
            which = np.asarray(self.camera)
            if cams.ndim != 3 or cams.shape[1:] != (4, 4) or not np.all(np.isfinite(cams)):
                raise ValueError(f"Corners.cameras: expected finite (C, 4, 4), got "
                                 f"{cams.shape}")
            if (which.shape != (off[-1],) or not np.issubdtype(which.dtype, np.integer)
                    or (which.size and not 0 <= which.min() <= which.max() < len(cams))):
                raise ValueError(f"Corners.camera: expected ({off[-1]},) indices into "
                                 f"{len(cams)} cameras")
            object.__setattr__(self, "cameras", cams)
            object.__setattr__(self, "camera", which.astype(np.int64))

    @classmethod
    def from_images(cls, images: Sequence[tuple | None], focal_px: FloatArray,
                    cameras: FloatArray | None = None) -> Corners:
        """From each observation's ``(points_xyz, normalised)``, or None where it has none;
        with fixed ``cameras``, ``(points_xyz, normalised, camera)``: which saw each
        corner."""
        rows = [im for im in images if im is not None]
        counts = [0 if im is None else len(im[0]) for im in images]
        xyz = np.concatenate([r[0] for r in rows]) if rows else np.zeros((0, 3))
        uv = np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, 2))
        which = None
        if cameras is not None:
            which = (np.concatenate([np.asarray(r[2], np.int64) for r in rows]) if rows
                     else np.zeros(0, np.int64))
        return cls(np.concatenate([[0], np.cumsum(counts)]), xyz, uv, focal_px, cameras,
                   which)

    def __len__(self) -> int:
        return len(self.offsets) - 1

    def view(self, k: int) -> CornerView | None:
        """Observation ``k``'s corners (None if it has none)."""
        a, b = self.offsets[k], self.offsets[k + 1]
        if a == b:
            return None
        if self.cameras is None:
            return CornerView(self.points_xyz[a:b], self.normalised[a:b], self.focal_px)
        which = self.camera[a:b]
        return CornerView(self.points_xyz[a:b], self.normalised[a:b], self.focal_px,
                          self.cameras[which], which)

    def take(self, index: np.ndarray | slice) -> Corners:
        """The observations ``index`` picks (a slice, a mask or indices), in its order."""
        rows = np.arange(len(self))[index]
        counts = self.offsets[rows + 1] - self.offsets[rows]
        offsets = np.concatenate([[0], np.cumsum(counts)])
        # each picked row's corners: its own start, then one after another
        picked = np.arange(offsets[-1]) + np.repeat(self.offsets[rows] - offsets[:-1], counts)
        return Corners(offsets, self.points_xyz[picked], self.normalised[picked], self.focal_px,
                       self.cameras, None if self.camera is None else self.camera[picked])
