"""The rendered mode's images, as OpenCV's detector sees them."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.aruco.detect import detect_markers, make_detector
from coloc_fg.aruco.markers import room_layout
from coloc_fg.sim.camera import EYE_R_OPENCV
from coloc_fg.sim.detection_model import project_layout
from coloc_fg.sim.render import MarkerRenderer


def _size_ratios(camera: Camera, views: int = 40) -> np.ndarray:
    """Each detected marker's size (mean distance of its corners to their centre) over the
    true one, from cameras at random places in the default room looking level."""
    layout = room_layout()
    renderer, detector = MarkerRenderer(camera, layout), make_detector(layout.dictionary)
    rng = np.random.default_rng(0)
    ratios = []
    for _ in range(views):
        eye = geo.euler_zyx(rng.uniform(0, 2 * np.pi), 0.0, 0.0)[:3, :3]
        position = [rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), 1.6]
        camera_T_world = geo.inverse(geo.make_pose(eye @ EYE_R_OPENCV, position))
        found = detect_markers(renderer.render(camera_T_world, None, rng), detector)
        true = project_layout(camera, layout, camera_T_world)
        where = {int(layout.ids[row]): k for k, row in enumerate(true.rows)}
        for marker_id, corners in zip(found.ids, found.corners, strict=True):
            t = true.corners[where[int(marker_id)]]
            ratios.append(np.linalg.norm(corners - corners.mean(0), axis=1).mean()
                          / np.linalg.norm(t - t.mean(0), axis=1).mean())
    return np.array(ratios)


@pytest.mark.parametrize("width, height, focal_px, low, high", [
    (640, 480, 400.0, 0.970, 0.985),  # measured: 0.977 mean over 446 markers
    (1280, 960, 800.0, 0.987, 0.997),  # 0.992 over 466
])
def test_opencvs_corners_sit_inside_the_rendered_square(width, height, focal_px, low, high):
    """The squares OpenCV's detector finds in rendered frames are a little smaller than the
    true ones (2 % at 640x480, 0.8 % at 1280x960): what a marker map cannot tell from
    markers a little deeper (README, "Real images": ``map``)."""
    ratios = _size_ratios(Camera.pinhole(width, height, focal_px))
    assert len(ratios) > 300
    assert low < ratios.mean() < high
