"""The ``graph_corners`` calibration: ``eye_T_camera``, each user's drifting alignment and
(optionally) the hand-placed markers' poses in one gtsam graph of the detected corners.

The ``graph`` calibration (:mod:`coloc_fg.calibration.graph`) takes the camera's PnP poses as
its measurements; the map of hand-placed markers (:mod:`.mapping`) is made before it, with a
free camera pose per image. Here both are one problem, as TagSLAM solves it: every image's
camera pose is the headset's own pose composed with the unknowns,

    world_T_camera_j = world_T_track(t_j) @ track_T_eye(t_j) @ eye_T_camera,

and the corners the camera saw are the measurements. Per user:

- a chain of keyframes ``A_k = world_T_track`` every ``keyframe_s`` (``BetweenFactorPose3``
  with the drift's covariance, each segment's first one held level; segments and drift as the
  ``graph`` calibration judges them, :mod:`coloc_fg.calibration.keyframes`);
- per image ``j`` its eye pose ``W_j``, tied to its keyframe by the headset's own pose at the
  capture instant on the headset clock (``BetweenFactorPose3(A_k, W_j, track_T_eye(t_j))``,
  the headset's white noise and the drift within the keyframe);
- one ``E = eye_T_camera``, and per detected corner a ``ProjectionFactorPPPCal3_S2`` on
  ``(W_j, E, corner point)`` (gtsam_unstable's: pose, body-to-sensor transform, point; the
  corners undistorted once onto the normalised plane, pixel sigma and robust loss of
  :class:`~coloc_fg.aruco.mapping.MappingParams`).

The corner points are the mapping's (:func:`~coloc_fg.aruco.mapping.priors`): with
``map_markers`` an anchor's are held, a mapped marker's tied into its printed square and
loosely to the plan (or its wall); without, every marker of the layout is held where it is.
The start is the ``graph`` calibration's ``body_T_eye`` and clock on the poses (and the
two-step map's markers). The clock offset enters through which headset pose each image is
paired with, so it is searched first, as the ``graph`` searches its own: the corner graph of
each recording (one for all with a shared clock), the markers held at the start's map, on
every third image, solved at three offsets 4 ms apart, and a parabola through its errors,
moved until its vertex is within half a step of the middle one (:func:`_clock_search`: the
start, the ``graph``'s clock on the poses, was 10-20 ms off on some of the mapping sweep's
recordings until the graph's keyframes were made rounding-proof). Then Levenberg-Marquardt
solves the lot at that clock; the covariance of ``eye_T_camera`` (and the mapped markers'
sigmas) is the marginal at the corners' noise as their misses measure it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import geometry as geo
from ..calibration.graph_model import BatchParams, add_chain
from ..calibration.keyframes import Keyframes, keyframes
from ..calibration.noise import params_from_summary
from ..calibration.pairing import paired
from ..calibration.result import CalibrationMethod, CalibrationResult
from ..clock import ClockModel
from ..errors import ConfigError
from ..factors import robust_noise
from ..geometry import FloatArray
from ..trajectory import Trajectory
from .camera import Camera
from .mapping import MappingParams, MarkerMap, marker_poses, priors
from .markers import MarkerLayout
from .stream import MarkerStream

#: keyframe length of the alignment chain [s], the ``graph`` calibration's own. Each image's
#: tie to its keyframe takes the drift within the keyframe as noise of its own, but the
#: images of a keyframe share that one random walk: the keyframes are short enough for it
#: to be small against the headset's white noise (at 0.5 s, about 1 mm at a walk,
#: eye_T_camera's covariance was too small by half: NEES 10.3 on 6 degrees of freedom)
KEYFRAME_S = 0.05
#: the least corner noise the covariances assume [px]: a noise-free recording's misses are
#: near 0, and at 0.01 px the system is too ill-conditioned for gtsam's elimination (it
#: failed so on short keyframes)
MIN_SIGMA_PX = 0.05
#: the clock search: every n-th image, the offsets' spacing [s], rounds at most, and how far
#: from the start's offset it may go [s] (the images used are those paired that far either
#: way, the same at every offset tried)
SEARCH_EVERY = 3
SEARCH_STEP_S = 0.004
SEARCH_ROUNDS = 5
SEARCH_REACH_S = 0.1


@dataclass(frozen=True)
class CornerRecording:
    """One user's calibration recording as the corner graph takes it."""

    track_T_eye: Trajectory  #: the headset's own poses
    stream: MarkerStream  #: the camera's images: its poses (on the start's layout), detections
    camera: Camera
    start: CalibrationResult  #: the ``graph`` calibration on the stream's poses


@dataclass(frozen=True)
class CornerCalibration:
    """Per recording its calibration (method ``graph_corners``), and the map if made."""

    results: list[CalibrationResult]
    markers: MarkerMap | None  #: the markers mapped along (None: held as given)


@dataclass(frozen=True)
class _User:
    """One user's images in the graph: image rows, headset poses, keyframes."""

    images: np.ndarray  #: the stream's image indices used
    b: FloatArray  #: (J, 4, 4) ``track_T_eye`` at each image's capture instant
    a: FloatArray  #: (J, 4, 4) each image's PnP ``world_T_camera`` (for the keyframes)
    kf: Keyframes
    params: BatchParams  #: the noise the ``graph`` weighed by


def _key(kind: str, user: int, i: int) -> int:
    import gtsam

    return gtsam.symbol(kind, 1_000_000 * user + i)


def _user(rec: CornerRecording, every: int, keyframe_s: float, offset_s: float | None = None,
          within_s: float = 0.0) -> _User:
    """The recording's images paired at the clock offset ``offset_s`` (default: the
    start's), those only that the start's clock pairs ``within_s`` either way too."""
    stream, start = rec.stream, rec.start
    if stream.detections is None:
        raise ValueError(f"graph_corners: the marker stream of {stream.body!r} keeps no "
                         "detections (the room cameras' streams do not)")
    track = rec.track_T_eye.deduplicated()
    measured = np.flatnonzero(stream.measured)
    capture = stream.capture_stamps[measured]
    inside = np.ones(len(measured), bool)
    for d in ((-within_s, within_s) if within_s else ()):
        inside &= paired(track, capture, _offset(start, start.clock_offset_s + d))[1]
    t, paired_here = paired(track, capture, _offset(start, offset_s))
    inside &= paired_here
    images, t = measured[inside][::every], t[inside][::every]
    if len(images) < 3:
        raise ValueError(f"graph_corners: only {len(images)} images of {stream.body!r} with a "
                         "pose fall inside the headset recording; it needs at least 3")
    params = params_from_summary(start.noise, BatchParams()) if start.noise else BatchParams()
    params = dataclasses.replace(params, keyframe_s=keyframe_s)
    a, b = stream.world_T_body[images], track.interpolate(t).poses
    kf = keyframes(a, b, t, params, params.drift, start.body_T_eye)
    return _User(images, b, a, kf, params)


def _offset(start: CalibrationResult, offset_s: float | None) -> ClockModel:
    """The start's clock with another offset (None: as it is)."""
    clock = start.clock
    return clock if offset_s is None else dataclasses.replace(clock, offset_s=offset_s)


def _chain(u: int, user: _User):
    """The user's alignment keyframes and eye poses: start values and factors."""
    import gtsam

    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    p, kf = user.params, user.kf
    for i in range(len(kf.used)):
        values.insert(_key("a", u, i), gtsam.Pose3(kf.means[i]))
    add_chain(graph, kf, p, p.drift, lambda i: _key("a", u, i))
    white = np.r_[np.full(3, np.radians(p.headset_rot_deg) ** 2), np.full(3, p.headset_pos_m ** 2)]
    for i in range(len(kf.used)):
        noise = gtsam.noiseModel.Diagonal.Variances(white + np.r_[np.zeros(3), kf.within[i]])
        for j in range(kf.bounds[i], kf.bounds[i + 1]):
            values.insert(_key("w", u, j), gtsam.Pose3(kf.means[i] @ user.b[j]))
            graph.add(gtsam.BetweenFactorPose3(_key("a", u, i), _key("w", u, j),
                                               gtsam.Pose3(user.b[j]), noise))
    return graph, values


def _corners(recordings: Sequence[CornerRecording], users: list[_User], index: dict[int, int],
             used: np.ndarray, noise):
    """A factor per corner of a used marker in every image; and every corner's image row,
    user, corner key and normalised point, for the misses."""
    import gtsam
    import gtsam_unstable
    from gtsam.symbol_shorthand import L

    graph = gtsam.NonlinearFactorGraph()
    seen = []
    for u, (rec, user) in enumerate(zip(recordings, users, strict=True)):
        f = rec.camera.focal_px
        K = gtsam.Cal3_S2(f[0], f[1], 0.0, 0.0, 0.0)
        for j, k in enumerate(user.images):
            det = rec.stream.detections.image(int(k))
            rows = np.array([index.get(int(m), -1) for m in det.ids])
            keep = rows >= 0
            keep[keep] = used[rows[keep]]
            if not keep.any():
                continue
            uv = rec.camera.normalise(det.corners[keep].reshape(-1, 2)).reshape(-1, 4, 2)
            for row, corners in zip(rows[keep], uv, strict=True):
                for c in range(4):
                    graph.add(gtsam_unstable.ProjectionFactorPPPCal3_S2(
                        corners[c] * f, noise, _key("w", u, j), _key("e", u, 0),
                        L(4 * row + c), K))
                    seen.append((u, j, 4 * row + c, corners[c], f))
    return graph, seen


def _misses(seen, result) -> FloatArray:
    """Every corner's miss at the solution, per pixel axis [px]."""
    from gtsam.symbol_shorthand import L

    out = np.empty((len(seen), 2))
    for n, (u, j, corner, uv, f) in enumerate(seen):
        world_T_camera = result.atPose3(_key("w", u, j)).matrix() \
            @ result.atPose3(_key("e", u, 0)).matrix()
        p = geo.transform_points(geo.inverse(world_T_camera), result.atPoint3(L(corner))[None])
        out[n] = (p[0, :2] / p[0, 2] - uv) * f
    return out.ravel()


def _seen(recordings: Sequence[CornerRecording], users: list[_User], index: dict[int, int],
          n: int) -> np.ndarray:
    """In how many of the images used each marker of the layout is seen."""
    seen = np.zeros(n, int)
    for rec, user in zip(recordings, users, strict=True):
        for k in user.images:
            ids = rec.stream.detections.image(int(k)).ids
            rows = np.unique([index[int(m)] for m in ids if int(m) in index]).astype(int)
            seen[rows] += 1
    return seen


def _graph(recordings: Sequence[CornerRecording], users: list[_User], layout: MarkerLayout,
           anchor: np.ndarray, mapped: np.ndarray, seen: np.ndarray, p: MappingParams,
           start_layout: MarkerLayout, corner_noise):
    """The whole graph: the markers' corner points, each user's chain and ``eye_T_camera``
    (started at its start's), every corner's factor; and the corners, for their misses."""
    import gtsam

    graph, values = priors(layout, anchor, mapped, seen, p, start_layout.world_corners())
    for u, (rec, user) in enumerate(zip(recordings, users, strict=True)):
        g, v = _chain(u, user)
        graph.push_back(g)
        values.insert(v)
        values.insert(_key("e", u, 0), gtsam.Pose3(geo.inverse(rec.start.body_T_eye)))
    g, corners = _corners(recordings, users, layout.index(), anchor | mapped, corner_noise)
    graph.push_back(g)
    return graph, values, corners


def _solve(graph, values, p: MappingParams):
    import gtsam

    lm = gtsam.LevenbergMarquardtParams()
    lm.setMaxIterations(p.max_iterations)
    return gtsam.LevenbergMarquardtOptimizer(graph, values, lm).optimize()


def _clock_search(recordings: Sequence[CornerRecording], layout: MarkerLayout,
                  p: MappingParams, keyframe_s: float) -> tuple[float, float | None]:
    """The clock offset (one for all of ``recordings``) at the minimum of the solved corner
    graph's error, the markers held as ``layout`` has them, on every ``SEARCH_EVERY``-th
    image: a parabola through three offsets ``SEARCH_STEP_S`` apart, moved (by at most two
    steps a round) until its vertex lies within half a step of the middle one; and the
    offset's sigma from the parabola's curvature (None where no bowl was found)."""
    start = recordings[0].start.clock_offset_s
    held = np.ones(len(layout), bool)
    noise = robust_noise(p.loss, np.full(2, p.corner_sigma_px))
    errors: dict[float, float] = {}

    def error(offset: float) -> float:
        offset = round(float(np.clip(offset, start - SEARCH_REACH_S, start + SEARCH_REACH_S)),
                       7)  # the same offset reached twice is solved once
        if offset not in errors:
            users = [_user(r, p.every * SEARCH_EVERY, keyframe_s, offset, SEARCH_REACH_S)
                     for r in recordings]
            seen = _seen(recordings, users, layout.index(), len(layout))
            graph, values, _ = _graph(recordings, users, layout, held, ~held, seen, p, layout,
                                      noise)
            errors[offset] = graph.error(_solve(graph, values, p))
        return errors[offset]

    h, centre, curvature = SEARCH_STEP_S, start, 0.0
    for _ in range(SEARCH_ROUNDS):
        y0, y1, y2 = error(centre - h), error(centre), error(centre + h)
        curvature = (y0 + y2 - 2.0 * y1) / h ** 2
        if curvature <= 0:  # no bowl: towards the lower side
            centre += 2 * h if y2 < y0 else -2 * h
            continue
        vertex = centre - h * (y2 - y0) / (2.0 * (y0 + y2 - 2.0 * y1))
        if abs(vertex - centre) <= h / 2:
            centre = vertex
            break
        centre += float(np.clip(vertex - centre, -2 * h, 2 * h))
    centre = float(np.clip(centre, start - SEARCH_REACH_S, start + SEARCH_REACH_S))
    # the error is half the chi-square: its curvature is 1 / sigma^2 (on a third of them)
    sigma = float(np.sqrt(1.0 / (SEARCH_EVERY * curvature))) if curvature > 0 else None
    return centre, sigma


def calibrate_on_corners(recordings: Sequence[CornerRecording], layout: MarkerLayout,
                         params: MappingParams | None = None, map_markers: bool = False,
                         start_layout: MarkerLayout | None = None,
                         keyframe_s: float = KEYFRAME_S, shared_clock: bool = False,
                         search_clock: bool = True) -> CornerCalibration:
    """Every recording's ``eye_T_camera`` and alignment from its corners in one graph (the
    markers shared); with ``map_markers`` the non-anchor markers of ``layout`` (the plan)
    mapped along, started from ``start_layout`` (a two-step map; default: the plan), those
    seen in fewer than ``min_images`` of the images used keeping their start. The
    recordings' streams hold their poses on ``start_layout`` (module docstring). With
    ``search_clock`` each recording's clock offset (``shared_clock``: one for all) is first
    searched on its corners, the markers held at ``start_layout`` (:func:`_clock_search`);
    else the starts' clocks are kept."""
    import gtsam

    p = params or MappingParams()
    if not recordings:
        raise ValueError("graph_corners: no recording to calibrate")
    start_layout = start_layout or layout
    if start_layout.ids != layout.ids:
        raise ConfigError("graph_corners: the start layout's markers are not the plan's")
    recordings = list(recordings)
    if search_clock:
        groups = [list(range(len(recordings)))] if shared_clock \
            else [[i] for i in range(len(recordings))]
        for group in groups:
            offset, sigma = _clock_search([recordings[i] for i in group], start_layout, p,
                                          keyframe_s)
            for i in group:
                rec = recordings[i]
                recordings[i] = dataclasses.replace(rec, start=dataclasses.replace(
                    rec.start, clock_offset_s=offset, clock_offset_sigma_s=sigma))
    users = [_user(r, p.every, keyframe_s) for r in recordings]
    seen = _seen(recordings, users, layout.index(), len(layout))
    anchor = np.asarray(layout.anchor, bool) if map_markers else np.ones(len(layout), bool)
    mapped = ~anchor & (seen >= p.min_images)
    graph, values, corners = _graph(recordings, users, layout, anchor, mapped, seen, p,
                                    start_layout,
                                    robust_noise(p.loss, np.full(2, p.corner_sigma_px)))
    result = _solve(graph, values, p)
    rms = float(np.sqrt(np.mean(_misses(corners, result) ** 2)))
    # the covariances with the corners' noise as their misses measure it
    measured, _, _ = _graph(recordings, users, layout, anchor, mapped, seen, p, start_layout,
                            gtsam.noiseModel.Isotropic.Sigma(2, max(rms, MIN_SIGMA_PX)))
    marginals = gtsam.Marginals(measured, result)
    out = []
    for u, (rec, user) in enumerate(zip(recordings, users, strict=True)):
        eye_T_camera = result.atPose3(_key("e", u, 0))
        # the tangent at eye_T_camera carried to its inverse's (Log(estimate^-1 truth))
        ad = eye_T_camera.AdjointMap()
        cov = ad @ marginals.marginalCovariance(_key("e", u, 0)) @ ad.T
        cams = np.array([result.atPose3(_key("w", u, j)).matrix() for j in range(len(user.b))])
        resid = np.linalg.norm((cams @ eye_T_camera.matrix())[:, :3, 3] - user.a[:, :3, 3],
                               axis=1)
        out.append(dataclasses.replace(
            rec.start, method=CalibrationMethod.GRAPH_CORNERS,
            body_T_eye=eye_T_camera.inverse().matrix(),
            world_T_track=result.atPose3(_key("a", u, len(user.kf.used) - 1)).matrix(),
            pairs=len(user.images), residual_rmse_m=float(np.sqrt(np.mean(resid ** 2))),
            body_T_eye_cov=cov))
    markers = None
    if map_markers:
        # a marker this graph does not map keeps its start (the two-step map's pose)
        poses, sigma = marker_poses(start_layout, mapped, result, marginals)
        mapped_layout = MarkerLayout(layout.dictionary, layout.size_m, layout.ids, poses,
                                     layout.anchor)
        markers = MarkerMap(mapped_layout, mapped, seen, sigma, rms,
                            int(sum(len(u.images) for u in users)))
    return CornerCalibration(out, markers)


__all__ = ["KEYFRAME_S", "CornerCalibration", "CornerRecording", "calibrate_on_corners"]
