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


def test_away_from_the_markers_the_frame_is_the_background_grey():
    """Only the markers' boxes are drawn on: every pixel more than a few pixels from any
    marker's print (its paper edge, one cell beyond the border) is exactly the background's
    grey under the frame's gain (its first draw), and the boxes show ink, paper and noise."""
    layout = room_layout()
    camera = Camera.pinhole()
    renderer = MarkerRenderer(camera, layout)
    light = renderer.lighting
    h = layout.size_m / 2 + layout.size_m / renderer.cells
    paper = geo.transform_points(layout.world_T_marker[:, None],
                                 np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]]))
    seen = 0
    for seed in range(6):
        eye = geo.euler_zyx(seed * np.pi / 3, 0.0, 0.0)[:3, :3]
        camera_T_world = geo.inverse(geo.make_pose(eye @ EYE_R_OPENCV, [0.3, -0.2, 1.6]))
        frame = renderer.render(camera_T_world, None, np.random.default_rng(seed))
        gain = np.random.default_rng(seed).uniform(*light.gain_range)
        grey = np.uint8(np.float32(light.background * gain))
        near = np.zeros(frame.shape, bool)
        corners = geo.transform_points(camera_T_world, paper)
        normals = (camera_T_world[:3, :3] @ layout.world_T_marker[:, :3, 2].T).T
        facing = np.einsum("ij,ij->i", corners.mean(axis=1), normals) < 0
        for quad in corners[np.all(corners[..., 2] > 0.05, axis=1) & facing]:
            px = camera.project(quad)
            x0, y0 = np.maximum(np.floor(px.min(axis=0)).astype(int) - 4, 0)
            x1, y1 = np.minimum(np.ceil(px.max(axis=0)).astype(int) + 4, frame.shape[::-1])
            if x1 - x0 > 20 and y1 - y0 > 20:
                near[y0:y1, x0:x1] = True
                box = frame[y0:y1, x0:x1]
                seen += 1
                assert box.min() < grey - 30 and box.max() > grey + 30  # ink and paper
                assert np.mean(box == grey) < 0.5  # noise on it
            elif x1 > x0 and y1 > y0:
                near[y0:y1, x0:x1] = True
        assert not near.all()
        assert np.all(frame[~near] == grey)
    assert seen >= 12
