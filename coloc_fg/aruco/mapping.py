"""Mapping the markers placed by hand: their room poses from what cameras saw of them.

A layout's *anchor* markers were measured and define the room frame; the others are where
they were meant to go, off by however well they were placed. :func:`map_markers` takes the
detections of one or more recordings (a camera walked around the room: the calibration
recordings) and solves, in one gtsam graph (a bundle adjustment, as TagSLAM's), every
image's camera pose and the corners of every other marker seen often enough:

- each detected corner is a ``GenericProjectionFactorCal3_S2`` on its image's camera pose and
  its corner point (pixel sigma ``corner_sigma_px``, a robust loss per corner), the corners
  undistorted once onto the normalised plane (:meth:`Camera.normalise`) and projected with
  the focal lengths only;
- an anchor's corners are known: points held by a prior of ``print_sigma_m``;
- a mapped marker's four corners are points tied into its printed square by six
  ``RangeFactor3`` (its four sides and two diagonals, ``print_sigma_m``: the six distances
  of a square also make it flat) and held loosely where the layout put them
  (``prior_sigma_m``, a regulariser for markers seen from few places) or, along the
  marker's normal, to the plane it was put in within ``wall_sigma_m`` (a marker taped to a
  flat wall is off its plan in the wall's plane: the depth the images see worst);
- every ``every``-th image with two markers of the layout is used, its camera started at its
  PnP pose on the layout as given.

The mapped marker's pose is the square fitted to its four points (Umeyama); its position
sigma comes from the graph's marginal covariance of the four. A marker seen in fewer than
``min_images`` of the images used keeps the layout's pose and is reported as not mapped.
Its seen corners are then left out, so that a badly placed marker does not pull the cameras.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..alignment import umeyama
from ..errors import ConfigError
from ..factors import RobustLoss, robust_noise
from ..geometry import FloatArray
from .camera import Camera
from .detect import DetectionLog
from .markers import MarkerLayout, marker_corners
from .pose import PoseLimits, camera_pose

#: the camera poses that start the mapping: every marker of the layout in the PnP, however
#: far the layout has it from where the image does (a hand-placed marker is off by cm)
_START = PoseLimits(max_marker_px=1000.0, max_position_sigma_m=100.0)
#: the six pairs of a square's corners: four sides, two diagonals
_PAIRS = ((0, 1), (1, 2), (2, 3), (3, 0), (0, 2), (1, 3))
#: the mapped markers' mean move along their normals above which the map is suspect [m]
DEPTH_WARNING_M = 0.005


@dataclass(frozen=True)
class MappingParams:
    """How :func:`map_markers` weighs what it sees (module docstring) [px, m]."""

    corner_sigma_px: float = 1.0
    loss: RobustLoss = RobustLoss.HUBER
    every: int = 1  #: every n-th image with two known markers
    min_images: int = 10  #: a marker seen in fewer of the images used is not mapped
    prior_sigma_m: float = 1.0  #: how far from the layout's pose a marker may be, loosely
    print_sigma_m: float = 0.0002  #: the printed squares' (and the anchors') accuracy
    #: how far a marker may be off the plane the layout puts it in (a flat wall); None:
    #: as far as elsewhere (``prior_sigma_m``)
    wall_sigma_m: float | None = None
    max_iterations: int = 100

    def __post_init__(self) -> None:
        for name, low, high in (("corner_sigma_px", 1e-3, 100.0), ("prior_sigma_m", 1e-4, 100.0),
                                ("print_sigma_m", 1e-7, 0.1)):
            v = getattr(self, name)
            if not low <= v <= high:
                raise ConfigError(f"MappingParams.{name} must be in [{low:g}, {high:g}], "
                                  f"got {v}")
        if not (1 <= self.every <= 1000 and 1 <= self.min_images <= 100_000
                and 1 <= self.max_iterations <= 10_000):
            raise ConfigError(f"MappingParams: every must be in 1-1000, min_images in "
                              f"1-100000 and max_iterations in 1-10000, got {self.every}, "
                              f"{self.min_images}, {self.max_iterations}")
        if self.loss not in tuple(RobustLoss):
            raise ConfigError(f"MappingParams.loss must be one of "
                              f"{', '.join(RobustLoss)}, got {self.loss!r}")


@dataclass(frozen=True)
class MarkerMap:
    """The layout with its mapped markers' poses, and how well each was seen."""

    layout: MarkerLayout  #: anchors and markers not mapped as given, the rest mapped
    mapped: np.ndarray  #: (M,) bool
    images: np.ndarray  #: (M,) images (of those used) that saw each marker
    #: (M,) the largest sigma of each mapped marker's position [m] (NaN: not mapped)
    position_sigma_m: FloatArray
    reprojection_px: float  #: RMS of the used corners' misses after the mapping
    images_used: int


@dataclass(frozen=True)
class _Image:
    camera: Camera
    rows: np.ndarray  #: layout rows of its markers
    normalised: FloatArray  #: (K, 4, 2)
    world_T_camera: FloatArray  #: its start


def _images(recordings: Sequence[tuple[DetectionLog, Camera]], layout: MarkerLayout,
            every: int) -> list[_Image]:
    index = layout.index()
    out = []
    for log, camera in recordings:
        taken = 0
        for k in range(len(log)):
            det = log.image(k)
            known = np.array([int(m) in index for m in det.ids], bool)
            if known.sum() < 2:
                continue
            taken += 1
            if (taken - 1) % every:
                continue
            start = camera_pose(det, layout, camera, _START)
            if start.world_T_camera is None:
                continue
            rows = np.array([index[int(m)] for m in det.ids[known]])
            normalised = camera.normalise(det.corners[known].reshape(-1, 2)).reshape(-1, 4, 2)
            out.append(_Image(camera, rows, normalised, start.world_T_camera))
    return out


def map_markers(recordings: Sequence[tuple[DetectionLog, Camera]], layout: MarkerLayout,
                params: MappingParams | None = None) -> MarkerMap:
    """The non-anchor markers of ``layout`` mapped from the detections of ``recordings``
    (each with its camera; module docstring)."""
    import gtsam
    from gtsam.symbol_shorthand import X

    p = params or MappingParams()
    images = _images(recordings, layout, p.every)
    anchor = np.asarray(layout.anchor, bool)
    seen = np.zeros(len(layout), int)
    for im in images:
        seen[im.rows] += 1
    if not np.any(seen[anchor]):
        raise ConfigError("marker mapping: no anchor marker was seen in an image with another "
                          "marker of the layout, so nothing ties the map to the room frame "
                          f"(anchors: {np.asarray(layout.ids)[anchor].tolist()})")
    mapped = ~anchor & (seen >= p.min_images)
    used = anchor | mapped
    graph, values = priors(layout, anchor, mapped, seen, p)
    for i, im in enumerate(images):
        if used[im.rows].any():
            values.insert(X(i), gtsam.Pose3(im.world_T_camera))
    corners = robust_noise(p.loss, np.full(2, p.corner_sigma_px))
    graph.push_back(_projections(images, used, corners))
    lm = gtsam.LevenbergMarquardtParams()
    lm.setMaxIterations(p.max_iterations)
    result = gtsam.LevenbergMarquardtOptimizer(graph, values, lm).optimize()
    miss = _misses(images, used, result)
    rms = float(np.sqrt(np.mean(miss ** 2))) if len(miss) else float("nan")
    marginals = None
    if mapped.any():
        # the covariance with the corners' noise as their misses measure it
        measured = gtsam.noiseModel.Isotropic.Sigma(2, max(rms, 0.01))
        graph, _ = priors(layout, anchor, mapped, seen, p)
        graph.push_back(_projections(images, used, measured))
        marginals = gtsam.Marginals(graph, result)
    poses, sigma = marker_poses(layout, mapped, result, marginals)
    out = MarkerLayout(layout.dictionary, layout.size_m, layout.ids, poses, layout.anchor)
    _check_depth(layout, out, mapped, p)
    return MarkerMap(out, mapped, seen, sigma, rms, len(images))


def marker_poses(layout: MarkerLayout, mapped: np.ndarray, result, marginals
                 ) -> tuple[FloatArray, FloatArray]:
    """Each mapped marker's pose, the square fitted to its four solved corner points
    (Umeyama), and the largest sigma of their centre from ``marginals``; the others as
    ``layout`` has them, their sigma NaN."""
    from gtsam.symbol_shorthand import L

    poses = layout.world_T_marker.copy()
    sigma = np.full(len(layout), np.nan)
    square = marker_corners(layout.size_m)
    centre = np.kron(np.full((1, 4), 0.25), np.eye(3))  # the centre of the four corners
    for row in np.flatnonzero(mapped):
        keys = [L(4 * row + c) for c in range(4)]
        rot, trans, _ = umeyama(square, np.array([result.atPoint3(k) for k in keys]))
        poses[row] = geo.make_pose(rot, trans)
        cov = centre @ joint_covariance(marginals, keys) @ centre.T
        sigma[row] = float(np.sqrt(np.linalg.eigvalsh(cov)[-1]))
    return poses, sigma


def joint_covariance(marginals, keys) -> FloatArray:
    """The joint marginal covariance of ``keys`` (a gtsam ``Marginals``), as one matrix."""
    import gtsam

    joint = gtsam.KeyVector()
    for k in keys:
        joint.append(k)
    return marginals.jointMarginalCovariance(joint).fullMatrix()


def _check_depth(planned: MarkerLayout, mapped_layout: MarkerLayout, mapped: np.ndarray,
                 p: MappingParams) -> None:
    """Warn where the mapped markers all moved along their normals by about the same: the
    mark of squares detected smaller (or larger) than printed, which the images' depth
    cannot tell from markers farther away (in rendered frames OpenCV's corners sit a fraction
    of a pixel inside the square, ``tests/sim/test_render.py``; a wall prior holds them)."""
    if mapped.sum() < 3:
        return
    normal = planned.world_T_marker[mapped, :3, 2]
    moved = mapped_layout.world_T_marker[mapped, :3, 3] - planned.world_T_marker[mapped, :3, 3]
    depth = np.einsum("ij,ij->i", normal, moved)
    if abs(np.mean(depth)) > DEPTH_WARNING_M:
        warnings.warn(
            f"marker mapping: the {int(mapped.sum())} mapped markers moved "
            f"{1000 * np.mean(depth):+.1f} mm along their normals on average (toward the "
            "camera: +) from the layout's planes: the detected squares may be smaller or "
            "larger than their size_m says (a bias of the detector's corners), which places "
            "every marker deeper or nearer"
            + ("; if they are on flat walls, a wall prior (wall_sigma_m, e.g. 0.005 m) holds "
               "them to the planned planes" if p.wall_sigma_m is None else ""),
            MappingWarning, stacklevel=3)


class MappingWarning(UserWarning):
    """A marker map that looks biased."""


def priors(layout: MarkerLayout, anchor: np.ndarray, mapped: np.ndarray, seen: np.ndarray,
           p: MappingParams, start: FloatArray | None = None):
    """The seen anchors' and mapped markers' corners: their priors (at ``layout``, the plan),
    their start values (``start``, (M, 4, 3) world corners, or the plan's), and the mapped
    ones' printed squares (module docstring)."""
    import gtsam
    from gtsam.symbol_shorthand import L

    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    held = gtsam.noiseModel.Isotropic.Sigma(3, p.print_sigma_m)
    side = gtsam.noiseModel.Isotropic.Sigma(1, p.print_sigma_m)
    wall = p.wall_sigma_m if p.wall_sigma_m is not None else p.prior_sigma_m
    square = marker_corners(layout.size_m)
    world = layout.world_corners()
    first = world if start is None else start
    for row in np.flatnonzero((anchor | mapped) & (seen > 0)):
        n = layout.world_T_marker[row, :3, 2]
        loose = gtsam.noiseModel.Gaussian.Covariance(
            p.prior_sigma_m ** 2 * (np.eye(3) - np.outer(n, n)) + wall ** 2 * np.outer(n, n))
        for c in range(4):
            values.insert(L(4 * row + c), first[row, c])
            graph.add(gtsam.PriorFactorPoint3(L(4 * row + c), world[row, c],
                                              held if anchor[row] else loose))
        if mapped[row]:
            for a, b in _PAIRS:
                graph.add(gtsam.RangeFactor3(L(4 * row + a), L(4 * row + b),
                                             float(np.linalg.norm(square[a] - square[b])),
                                             side))
    return graph, values


def _projections(images: list[_Image], used: np.ndarray, noise):
    """A projection factor for every corner of a used marker in every image."""
    import gtsam
    from gtsam.symbol_shorthand import L, X

    graph = gtsam.NonlinearFactorGraph()
    calibrations: dict[int, gtsam.Cal3_S2] = {}
    for i, im in enumerate(images):
        keep = used[im.rows]
        f = im.camera.focal_px
        K = calibrations.setdefault(id(im.camera), gtsam.Cal3_S2(f[0], f[1], 0.0, 0.0, 0.0))
        for row, uv in zip(im.rows[keep], im.normalised[keep], strict=True):
            for c in range(4):
                graph.add(gtsam.GenericProjectionFactorCal3_S2(
                    uv[c] * f, noise, X(i), L(4 * row + c), K))
    return graph


def _misses(images: list[_Image], used: np.ndarray, result) -> FloatArray:
    """Every used corner's miss after the mapping, per pixel axis [px]."""
    from gtsam.symbol_shorthand import L, X

    out = []
    for i, im in enumerate(images):
        keep = used[im.rows]
        if not keep.any():
            continue
        camera_T_world = geo.inverse(result.atPose3(X(i)).matrix())
        points = np.array([[result.atPoint3(L(4 * row + c)) for c in range(4)]
                           for row in im.rows[keep]]).reshape(-1, 3)
        p = geo.transform_points(camera_T_world, points)
        out.append(((p[:, :2] / p[:, 2:] - im.normalised[keep].reshape(-1, 2))
                    * im.camera.focal_px).ravel())
    return np.concatenate(out) if out else np.zeros(0)
