"""The fast mode's model fitted to the rendered mode, and the two compared.

:func:`single_marker_views` renders one marker from chosen distances and angles (or models
it, ``mode="fast"``) and measures what the detector gives; :func:`fit_detection_model` fits
:class:`~coloc_fg.sim.detection_model.DetectionModel`'s constants to rendered views
(``experiments/fit_detection_model.py`` prints them); :func:`agreement` compares the modes
cell by cell (``tests/sim/test_detection_fit.py``), from views or from their cells' figures
as :func:`save_cell_stats` wrote them (rendering enough views takes minutes).
"""

from __future__ import annotations

import dataclasses
from dataclasses import astuple, dataclass, fields
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from .. import geometry as geo
from ..aruco.camera import Camera
from ..aruco.detect import detect_markers, make_detector, marker_poses
from ..aruco.markers import MarkerLayout, facing
from ..errors import FormatError
from ..io._text import numbered_rows, parse_floats, read_text
from .detection_model import DetectionModel, FastDetector, project_layout, split_affine
from .render import Lighting, MarkerRenderer

FloatArray = geo.FloatArray

FLIP_DEG = 10.0  #: a marker pose whose rotation is off by more than this is a flip
WRONG_CORNER_PX = 1.5  #: a corner further off than this (per axis) ran off


@dataclass(frozen=True)
class Views:
    """One marker seen again and again: per view, what was set and what the detector gave."""

    distance_m: FloatArray  #: (N,)
    angle_deg: FloatArray  #: (N,)
    blur_px: FloatArray  #: (N,) the marker's image motion during the exposure
    side: FloatArray  #: (N,) mean edge [px]
    tan_theta: FloatArray  #: (N,)
    detected: np.ndarray  #: (N,) bool
    corners: FloatArray  #: (N, 4, 2) the true corners [px]
    corner_error: FloatArray  #: (N, 4, 2) [px], NaN where not detected
    flipped: np.ndarray  #: (N,) the marker's best IPPE pose is the wrong flip


def _view(layout: MarkerLayout, distance: float, angle_deg: float,
          rng: np.random.Generator) -> FloatArray:
    """``camera_T_world`` of a camera ``distance`` from the marker, ``angle_deg`` off its
    normal (about a random axis), looking at it with a random roll and the marker somewhere
    in the middle of the image."""
    world_T_marker = layout.world_T_marker[0]
    azimuth = rng.uniform(0, 2 * np.pi)
    a = np.radians(angle_deg)
    view = world_T_marker[:3, :3] @ np.array([np.sin(a) * np.cos(azimuth),
                                              np.sin(a) * np.sin(azimuth), np.cos(a)])
    z = -view
    helper = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(z, helper)
    x /= np.linalg.norm(x)
    look = np.column_stack([x, np.cross(z, x), z]) @ geo.rot_z(rng.uniform(0, 2 * np.pi))[:3, :3]
    shift = rng.uniform(-0.15, 0.15, 2) * distance  # the marker off the image's centre
    world_T_camera = geo.make_pose(look, world_T_marker[:3, 3] + distance * view) \
        @ geo.make_pose(np.eye(3), [shift[0], shift[1], 0.0])
    return geo.inverse(world_T_camera)


def single_marker_views(camera: Camera, distances_m, angles_deg, per_cell: int,
                        mode: str = "rendered", blur_px=(0.0,), seed: int = 0,
                        model: DetectionModel | None = None, pixel_noise: float = 3.0
                        ) -> Views:
    """One 0.2 m marker of ``DICT_4X4_100`` seen ``per_cell`` times at each distance, angle
    and blur, rendered and detected by OpenCV's detector (``rendered``) or modelled
    (``fast``); the draws depend on ``seed`` only."""
    layout = MarkerLayout("DICT_4X4_100", 0.2, (7,), facing(np.zeros(3), [0, 0, 1])[None],
                          (True,))
    rng = np.random.default_rng(seed)
    if mode == "rendered":
        renderer = MarkerRenderer(camera, layout, Lighting(pixel_noise=pixel_noise))
        detector = make_detector(layout.dictionary)
    else:
        fast = FastDetector(camera, layout, model or DetectionModel())
    cols: dict[str, list] = {f.name: [] for f in fields(Views)}
    for d in distances_m:
        for ang in angles_deg:
            for b in blur_px:
                for _ in range(per_cell):
                    camera_T_world = _view(layout, d, ang, rng)
                    direction = rng.uniform(0, 2 * np.pi)
                    motion = np.array([[b * np.cos(direction), b * np.sin(direction)]])
                    p = project_layout(camera, layout, camera_T_world)
                    if mode == "rendered":
                        det = detect_markers(renderer.render(camera_T_world, motion, rng),
                                             detector)
                    else:
                        det = fast.detect(camera_T_world, motion, rng)
                    hit = len(det) == 1 and det.ids[0] == 7 and len(p.rows) == 1
                    err = np.full((4, 2), np.nan)
                    flipped = False
                    if hit:
                        err = det.corners[0] - p.corners[0]
                        mp = marker_poses(det, camera, layout.size_m)[0]
                        true = (camera_T_world @ layout.world_T_marker[0])[:3, :3]
                        turn = geo.rotation_angle(true.T @ mp.camera_T_marker[0][:3, :3])
                        flipped = bool(np.degrees(turn) > FLIP_DEG)
                    side = p.side[0] if len(p.rows) else np.nan
                    for key, value in (("distance_m", d), ("angle_deg", ang), ("blur_px", b),
                                       ("side", side),
                                       ("tan_theta", p.tan_theta[0] if len(p.rows) else np.nan),
                                       ("detected", hit),
                                       ("corners", p.corners[0] if len(p.rows)
                                        else np.full((4, 2), np.nan)),
                                       ("corner_error", err),
                                       ("flipped", flipped)):
                        cols[key].append(value)
    return Views(**{k: np.array(v) for k, v in cols.items()})


def fit_detection_model(views: Views) -> DetectionModel:
    """The model's constants that make rendered ``views`` most likely, in two steps: the
    views without blur give the static terms, those with blur then the blur terms. The
    detection probability by a Bernoulli likelihood; the corner noise by a Gaussian one over
    the views whose corners are all within ``WRONG_CORNER_PX``; the rate of the others (a
    corner that ran off) by a Bernoulli one, and their size from them; the share of the
    noise that is not affine as a ratio of sums."""
    start = DetectionModel()
    ok = np.isfinite(views.side)
    still = views.blur_px == 0

    def nelder_mead(f, x0):
        return minimize(f, np.asarray(x0, float), method="Nelder-Mead",
                        options={"maxiter": 20_000, "maxfev": 20_000, "xatol": 1e-5,
                                 "fatol": 1e-7}).x

    def bernoulli_nll(model: DetectionModel, sel: np.ndarray) -> float:
        p = np.clip(model.probability(views.side[sel], views.tan_theta[sel],
                                      views.blur_px[sel]), 1e-9, 1 - 1e-9)
        return -float(np.sum(np.where(views.detected[sel], np.log(p), np.log1p(-p))))

    def static_detection(x):
        return DetectionModel(x[0], np.exp(x[1]), x[2], max_blur_ratio=1e9)

    xs = nelder_mead(lambda x: bernoulli_nll(static_detection(x), ok & still),
                     [start.min_side_px, np.log(start.side_width_px), start.side_cos_power])

    def blur_detection(x):
        return DetectionModel(xs[0], np.exp(xs[1]), xs[2], x[0], np.exp(x[1]))

    xb = nelder_mead(lambda x: bernoulli_nll(blur_detection(x), ok & ~still),
                     [start.max_blur_ratio, np.log(start.blur_ratio_width)])

    det = views.detected & ok
    err = views.corner_error
    good = det.copy()
    good[det] = np.nanmax(np.abs(err[det]), axis=(1, 2)) < WRONG_CORNER_PX
    wrong = det & ~good
    sq = np.where(good, np.nansum(np.where(good[:, None, None], err, 0.0) ** 2, axis=(1, 2)),
                  0.0)

    def noise_nll(model: DetectionModel, sel: np.ndarray) -> float:
        var = model.corner_sigma(views.side[sel], views.tan_theta[sel],
                                 views.blur_px[sel]) ** 2
        return float(np.sum(4.0 * np.log(var) + sq[sel] / (2 * var)))

    n_side = len(start.side_nodes_px)

    def static_noise(x):
        return dataclasses.replace(start, sigma_at_side_px=tuple(np.exp(x[:n_side])),
                                   angle_gain=(1.0, *np.exp(x[n_side:])), blur=0.0)

    x0 = np.log([*start.sigma_at_side_px, *start.angle_gain[1:]])
    fitted = static_noise(minimize(lambda x: noise_nll(static_noise(x), good & still), x0,
                                   method="L-BFGS-B").x)

    def blur_noise(x):
        return dataclasses.replace(fitted, blur=np.exp(x[0]))

    xk = np.exp(nelder_mead(lambda x: noise_nll(blur_noise(x), good & ~still),
                            np.log([start.blur])))
    seen_still = det & still  # with blur, corners are off for another reason

    def wrong_nll(x) -> float:
        model = DetectionModel(wrong_angle_deg=x[0], wrong_angle_width_deg=np.exp(x[1]),
                               wrong_side_slope=x[2])
        p = np.clip(model.wrong_probability(views.side[seen_still],
                                            views.tan_theta[seen_still]), 1e-9, 1 - 1e-9)
        return -float(np.sum(np.where(wrong[seen_still], np.log(p), np.log1p(-p))))

    xw = nelder_mead(wrong_nll, [start.wrong_angle_deg, np.log(start.wrong_angle_width_deg),
                                 start.wrong_side_slope])
    wrong &= still
    if wrong.any():  # the corner furthest off in each, less the noise the others have
        far = np.max(np.abs(err[wrong]).reshape(int(wrong.sum()), -1), axis=1)
        rest = fitted.corner_sigma(views.side[wrong], views.tan_theta[wrong], 0.0)
        wrong_sigma = float(np.sqrt(max(np.mean(far ** 2) - np.mean(rest ** 2), 1e-6)))
    else:
        wrong_sigma = start.wrong_sigma_px
    # the share of the corner noise that is not affine: the ratio of the sums (the mean of
    # each view's ratio would be biased), over views up to 60 degrees (beyond, corners that
    # ran off by less than WRONG_CORNER_PX add to it)
    inliers = good & still & (views.tan_theta <= np.tan(np.radians(60.0)))
    _, projective = split_affine(views.corners[inliers], err[inliers])
    share = float(np.sum(projective ** 2) / np.sum(err[inliers] ** 2))

    def rounded(v):
        return float(f"{v:.3g}")

    return dataclasses.replace(
        fitted, min_side_px=rounded(xs[0]), side_width_px=rounded(np.exp(xs[1])),
        side_cos_power=rounded(xs[2]), max_blur_ratio=rounded(xb[0]),
        blur_ratio_width=rounded(np.exp(xb[1])),
        sigma_at_side_px=tuple(map(rounded, fitted.sigma_at_side_px)),
        angle_gain=tuple(map(rounded, fitted.angle_gain)), blur=rounded(xk[0]),
        wrong_angle_deg=rounded(xw[0]), wrong_angle_width_deg=rounded(np.exp(xw[1])),
        wrong_side_slope=rounded(xw[2]),
        wrong_sigma_px=rounded(wrong_sigma), projective_fraction=rounded(share))


def describe(model: DetectionModel) -> str:
    """The model as the Python that builds it."""
    args = ", ".join(f"{f.name}={v!r}" for f, v in zip(fields(model), astuple(model),
                                                       strict=True))
    return f"DetectionModel({args})"


def concatenate(*views: Views) -> Views:
    """Views of several calls as one."""
    return Views(**{f.name: np.concatenate([getattr(v, f.name) for v in views])
                    for f in fields(Views)})


@dataclass(frozen=True)
class CellStats:
    """What the detector gave in one cell of distance and angle."""

    distance_m: float
    angle_deg: float
    detection_rate: float
    corner_rms_px: float  #: over the views whose corners are within WRONG_CORNER_PX
    wrong_rate: float  #: of detected views, those with a corner further off
    flip_rate: float  #: of detected views, those whose best IPPE pose is the flip
    detected: int


def cell_stats(views: Views, distances_m, angles_deg) -> list[CellStats]:
    """Per distance and angle (any blur), the detector's figures."""
    out = []
    for d in distances_m:
        for a in angles_deg:
            sel = (views.distance_m == d) & (views.angle_deg == a)
            det = sel & views.detected
            err = views.corner_error[det]
            inlier = np.max(np.abs(err), axis=(1, 2)) < WRONG_CORNER_PX if det.any() \
                else np.zeros(0, bool)
            rms = float(np.sqrt(np.mean(err[inlier] ** 2))) if inlier.any() else np.nan
            n = int(det.sum())
            out.append(CellStats(float(d), float(a), float(views.detected[sel].mean()), rms,
                                 float(np.mean(~inlier)) if n else np.nan,
                                 float(views.flipped[det].mean()) if n else np.nan, n))
    return out


def grid_flip_rate(stats: list[CellStats]) -> float:
    """The flip rate over every detection of the cells."""
    detected = sum(c.detected for c in stats)
    flips = sum(round(c.flip_rate * c.detected) for c in stats if c.detected)
    return flips / detected if detected else float("nan")


def agreement(rendered: Views | list[CellStats], fast: Views | list[CellStats], distances_m,
              angles_deg) -> tuple[list[tuple[CellStats, CellStats]], float, float]:
    """The two modes cell by cell, and their flip rates over every detection; either given
    as views or as their cells' figures (:func:`load_cell_stats`), cell for cell the grid
    of ``distances_m`` and ``angles_deg``."""
    grid = [(float(d), float(a)) for d in distances_m for a in angles_deg]

    def stats(x: Views | list[CellStats]) -> list[CellStats]:
        cells = x if isinstance(x, list) else cell_stats(x, distances_m, angles_deg)
        if [(c.distance_m, c.angle_deg) for c in cells] != grid:
            raise ValueError(f"agreement: the cells are not those of distances {distances_m} "
                             f"x angles {angles_deg}")
        return cells

    a, b = stats(rendered), stats(fast)
    return list(zip(a, b, strict=True)), grid_flip_rate(a), grid_flip_rate(b)


CELL_COLUMNS = tuple(f.name for f in fields(CellStats))


def save_cell_stats(path: str | Path, stats: list[CellStats], comment: str = "") -> None:
    """The cells' figures as a CSV file with a header of :class:`CellStats`' fields, after
    ``comment``'s lines (each starting ``#``); every figure must be finite (a cell with a
    view whose corners are all within ``WRONG_CORNER_PX``)."""
    for c in stats:
        if not np.all(np.isfinite(astuple(c))):
            raise ValueError(f"save_cell_stats: the cell at {c.distance_m} m, {c.angle_deg} "
                             "deg has no figures to store (no view detected with its "
                             "corners close)")
    lines = [f"# {c}" for c in comment.splitlines()] + [",".join(CELL_COLUMNS)]
    lines += [",".join(repr(v) for v in astuple(c)) for c in stats]
    Path(path).write_text("\n".join(lines) + "\n")


def load_cell_stats(path: str | Path) -> list[CellStats]:
    """The cells' figures :func:`save_cell_stats` wrote; a :class:`FormatError` names the
    line of anything else."""
    rows = numbered_rows(path, read_text(path), ",")
    first = next(rows, None)
    if first is None or tuple(first[1]) != CELL_COLUMNS:
        raise FormatError(path, f"expected the header {','.join(CELL_COLUMNS)}",
                          line=first[0] if first else None)
    out = []
    for line, values in rows:
        if len(values) != len(CELL_COLUMNS):
            raise FormatError(path, f"{len(values)} fields; expected {len(CELL_COLUMNS)} "
                              "like the header", line=line)
        v = parse_floats(path, line, values, ", ".join(CELL_COLUMNS))
        if not (0 <= v[2] <= 1 and 0 <= v[4] <= 1 and 0 <= v[5] <= 1 and v[3] > 0
                and v[6] >= 0 and v[6] == int(v[6])):
            raise FormatError(path, "rates must be in [0, 1], corner_rms_px > 0 and detected "
                              "a count", line=line)
        out.append(CellStats(*v[:6], int(v[6])))
    if not out:
        raise FormatError(path, "no cells after the header")
    return out
