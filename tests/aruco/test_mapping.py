"""Mapping hand-placed markers: exact without noise, within 5 mm from a simulated 60 s
calibration walk with the fast detector; anchors held, rarely seen markers left as planned,
an unanchored map refused."""

import warnings

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.aruco.detect import DetectionLog, Detections
from coloc_fg.aruco.mapping import MappingParams, MappingWarning, map_markers
from coloc_fg.aruco.markers import placed, room_layout
from coloc_fg.errors import ConfigError
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import EYE_R_OPENCV, ArucoModel, LayoutSpec
from coloc_fg.sim.detection_model import project_layout
from coloc_fg.sim.scenario import CALIBRATION, placed_layout

CAM = Camera.pinhole()
PLANNED = room_layout()


def _errors(layout, truth, rows):
    miss = geo.inverse(layout.world_T_marker[rows]) @ truth.world_T_marker[rows]
    return np.linalg.norm(miss[:, :3, 3], axis=1), np.degrees(geo.rotation_angle(miss))


def _walk(truth, n=240, hide=()):
    """What a camera sees of ``truth`` turning on a circle of 1.5 m at 1.6 m height, looking
    out at the walls (exact corners; the markers ``hide`` never)."""
    images = []
    for k in range(n):
        a = 2 * np.pi * k / n
        position = [1.5 * np.cos(3 * a), 1.5 * np.sin(3 * a), 1.6]
        eye = geo.euler_zyx(a * 2, 0.15 * np.sin(5 * a), 0.0)[:3, :3]
        world_T_camera = geo.make_pose(eye @ EYE_R_OPENCV, position)
        p = project_layout(CAM, truth, geo.inverse(world_T_camera))
        rows = p.rows[p.inside]
        shown = ~np.isin(np.asarray(truth.ids)[rows], hide)
        rows, corners = rows[shown], p.corners[p.inside][shown]
        images.append(Detections(np.asarray(truth.ids)[rows], corners))
    return DetectionLog.from_images(images)


def test_without_noise_the_placed_markers_are_recovered_exactly():
    truth = placed(PLANNED, 0.03, 3.0, np.random.default_rng(0), wall_m=0.002)
    found = map_markers([(_walk(truth), CAM)], PLANNED, MappingParams(min_images=3))
    rows = np.flatnonzero(found.mapped)
    assert len(rows) >= 40
    pos, rot = _errors(found.layout, truth, rows)
    assert pos.max() < 1e-4 and rot.max() < 0.01  # tight: only the priors pull
    planned_pos, _ = _errors(PLANNED, truth, rows)
    assert planned_pos.mean() > 0.02  # they were off by cm
    assert found.reprojection_px < 1e-3
    anchor = np.asarray(PLANNED.anchor)
    np.testing.assert_array_equal(found.layout.world_T_marker[anchor],
                                  PLANNED.world_T_marker[anchor])
    # those not mapped keep the planned pose and have no sigma
    np.testing.assert_array_equal(found.layout.world_T_marker[~found.mapped],
                                  PLANNED.world_T_marker[~found.mapped])
    assert np.all(np.isnan(found.position_sigma_m[~found.mapped]))
    assert np.all(found.position_sigma_m[found.mapped] > 0)


def test_a_marker_seen_too_rarely_is_not_mapped():
    truth = placed(PLANNED, 0.03, 3.0, np.random.default_rng(1))
    log = _walk(truth, n=60)
    few = MappingParams(min_images=1)
    many = MappingParams(min_images=int(log.offsets[-1]))  # more than any marker is seen in
    assert map_markers([(log, CAM)], PLANNED, few).mapped.sum() > 20
    none = map_markers([(log, CAM)], PLANNED, many)
    assert not none.mapped.any()
    np.testing.assert_array_equal(none.layout.world_T_marker, PLANNED.world_T_marker)


def test_a_calibration_walk_maps_the_markers_within_5_mm():
    """Seed 0's room, its markers 3 cm / 3 degrees off their plan (2 mm off the wall), one
    user's 60 s calibration recording in the fast mode: measured 1.7 mm mean, 7.5 mm worst
    without the wall prior, 1.35 / 3.3 mm with a 5 mm one."""
    model = ArucoModel(layout=LayoutSpec(placement_error_m=0.03, placement_error_deg=3.0,
                                         wall_error_m=0.002))
    rec = simulate(CALIBRATION, SimConfig(duration_s=60.0, reference="aruco", aruco=model),
                   seed=0, run=1).users[0]
    truth = placed_layout(model, 0)
    planned = model.layout.build()
    with warnings.catch_warnings():
        warnings.simplefilter("error", MappingWarning)  # the fast mode's corners: no bias
        found = map_markers([(rec.reference.detections, model.camera())], planned,
                            MappingParams(wall_sigma_m=0.005))
    rows = np.flatnonzero(found.mapped)
    assert len(rows) == 52  # every marker but the four anchors
    pos, rot = _errors(found.layout, truth, rows)
    assert pos.max() < 0.005 and pos.mean() < 0.002
    assert rot.max() < 1.0
    # the sigmas are of the errors' size (not 3x off either way; measured: the RMS error is
    # 1.01 times the RMS sigma, 1.14 without the wall prior)
    ratio = np.sqrt(np.mean(pos ** 2) / np.mean(found.position_sigma_m[rows] ** 2))
    assert 0.33 < ratio < 3.0
    # without the wall prior: the depth is seen worse
    free = map_markers([(rec.reference.detections, model.camera())], planned)
    pos, _ = _errors(free.layout, truth, rows)
    assert pos.max() < 0.01 and pos.mean() < 0.0025


def test_a_map_with_no_anchor_in_view_is_refused():
    anchors = np.asarray(PLANNED.ids)[np.asarray(PLANNED.anchor)]
    with pytest.raises(ConfigError, match=r"no anchor marker was seen.*anchors: \[3, 17, 31"):
        map_markers([(_walk(PLANNED, n=60, hide=anchors), CAM)], PLANNED)


@pytest.mark.parametrize("bad, match", [
    ({"corner_sigma_px": 0.0}, "corner_sigma_px"),
    ({"every": 0}, "every must be"),
    ({"print_sigma_m": 1.0}, "print_sigma_m"),
    ({"loss": "l2"}, "loss must be one of huber, cauchy"),
])
def test_bad_mapping_settings_are_named(bad, match):
    with pytest.raises(ConfigError, match=match):
        MappingParams(**bad)
