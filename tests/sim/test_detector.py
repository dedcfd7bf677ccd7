"""A simulated camera's detector in either mode, on the same images."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.sim.camera import ArucoModel
from coloc_fg.sim.detector import SimDetector


def _looking_at_the_wall(n):
    """Cameras 1.6 m up, 1.5-3 m from the +x wall's markers, looking at it."""
    rotation = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    xyz = np.column_stack([np.linspace(0.5, 2.0, n), np.linspace(-0.3, 0.3, n),
                           np.full(n, 1.6)])
    return geo.inverse(geo.make_pose(np.broadcast_to(rotation, (n, 3, 3)), xyz))


@pytest.mark.parametrize("mode", ["fast", "rendered"])
def test_either_mode_finds_the_markers_in_view_where_they_are(mode):
    model = ArucoModel()
    layout, camera = model.layout.build(), model.camera()
    detector = SimDetector(mode, camera, layout, model.detection, model.pixel_noise)
    camera_T_world = _looking_at_the_wall(4)
    rng = np.random.default_rng(2)
    found = detector.detect_frames(camera_T_world, np.zeros((4, len(layout.ids), 2)), rng,
                                   rng.spawn(4))
    row_of = {int(marker): row for row, marker in enumerate(layout.ids)}
    for pose, seen in zip(camera_T_world, found, strict=True):
        assert len(seen) >= 4
        rows = [row_of[int(marker)] for marker in seen.ids]
        truth = camera.project(geo.transform_points(pose, layout.world_corners()[rows]))
        assert np.median(np.abs(seen.corners - truth)) < 0.5


def test_the_rendered_mode_needs_a_generator_per_image_and_a_mode_is_named():
    model = ArucoModel()
    layout, camera = model.layout.build(), model.camera()
    rendered = SimDetector("rendered", camera, layout, model.detection, 3.0)
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="expected 2 of them"):
        rendered.detect_frames(_looking_at_the_wall(2), np.zeros((2, len(layout.ids), 2)), rng,
                               None)
    with pytest.raises(ValueError, match="expected one of fast, rendered"):
        SimDetector("painted", camera, layout, model.detection, 3.0)
