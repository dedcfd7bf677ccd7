"""The fast mode's detector model applied to many camera poses at once."""

import numpy as np

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera
from coloc_fg.sim.camera import ArucoModel
from coloc_fg.sim.detection_model import (
    FastDetector,
    _image,
    _in_front,
    _may_be_inside,
    image_motion,
    project_layout,
)


def _world_T_camera(rng, n):
    """Cameras 1.6 m up in the default room, looking level in random directions (x right,
    y down, z forward), and last one outside the room looking away from it (sees nothing)."""
    yaw = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.zeros((n, 3, 3))
    rotation[:, :, 0] = np.stack([s, -c, np.zeros(n)], axis=1)
    rotation[:, 2, 1] = -1.0
    rotation[:, :, 2] = np.stack([c, s, np.zeros(n)], axis=1)
    xyz = np.column_stack([rng.uniform(-2.5, 2.5, (n, 2)), np.full(n, 1.6)])
    rotation[-1], xyz[-1] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]]), (10.0, 0.0, 1.6)
    return geo.make_pose(rotation, xyz)


def _setup(seed=3, n=11):
    model = ArucoModel()
    layout = model.layout.build()
    rng = np.random.default_rng(seed)
    camera_T_world = geo.inverse(_world_T_camera(rng, n))
    motion = rng.normal(0.0, 2.0, (n, len(layout.ids), 2))
    return FastDetector(model.camera(), layout, model.detection), camera_T_world, motion


def test_detecting_frames_at_once_is_detecting_them_one_after_the_other(monkeypatch):
    fast, camera_T_world, motion = _setup()
    monkeypatch.setattr(FastDetector, "CHUNK", 4)  # chunks of 4, 4 and 3 frames
    at_once = fast.detect_frames(camera_T_world, motion, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    one_by_one = [fast.detect(pose, moved, rng)
                  for pose, moved in zip(camera_T_world, motion, strict=True)]
    assert len(at_once) == len(camera_T_world)
    assert sum(len(d) > 0 for d in at_once) >= 8 and len(at_once[-1]) == 0
    for a, b in zip(at_once, one_by_one, strict=True):
        assert np.array_equal(a.ids, b.ids) and np.array_equal(a.corners, b.corners)


def test_each_frame_finds_its_own_markers_where_its_camera_sees_them():
    fast, camera_T_world, motion = _setup()
    found = fast.detect_frames(camera_T_world, np.zeros_like(motion), np.random.default_rng(5))
    ids = np.asarray(fast.layout.ids)
    row_of = {int(marker): row for row, marker in enumerate(ids)}
    corners = fast.layout.world_corners()
    for pose, seen in zip(camera_T_world, found, strict=True):
        visible = project_layout(fast.camera, fast.layout, pose)
        assert set(seen.ids) <= set(ids[visible.rows[visible.inside]])
        rows = [row_of[int(marker)] for marker in seen.ids]
        truth = fast.camera.project(geo.transform_points(pose, corners[rows]))
        if len(seen):  # the model's corner noise: a fraction of a pixel, a run-off corner more
            assert np.median(np.abs(seen.corners - truth)) < 0.5


def test_image_motion_of_many_pose_pairs_is_each_pair_s():
    fast, camera_T_world, _ = _setup()
    step = geo.exp(np.random.default_rng(7).normal(0.0, 0.01, (len(camera_T_world), 6)))
    moved = step @ camera_T_world
    at_once = image_motion(fast.camera, fast.layout, camera_T_world, moved)
    each = np.stack([image_motion(fast.camera, fast.layout, a, b)
                     for a, b in zip(camera_T_world, moved, strict=True)])
    assert at_once.shape == (len(camera_T_world), len(fast.layout.ids), 2)
    assert np.array_equal(at_once, each) and np.abs(at_once).max() > 1.0


def test_the_markers_left_unprojected_are_behind_the_camera_or_outside_its_image():
    """The fast mode transforms only the markers whose centre is deep enough and projects
    only those whose centre falls in the image. On 400 tilted cameras: every marker
    transformed gives the same markers in front, bit for bit; every one in front projected
    shows that none it leaves out has its four corners in the image, with or without lens
    distortion."""
    fast, _, _ = _setup()
    rng = np.random.default_rng(11)
    tilt = geo.exp(np.column_stack([rng.normal(0.0, 0.5, (400, 3)), np.zeros((400, 3))]))
    camera_T_world = tilt @ geo.inverse(_world_T_camera(rng, 400))
    corners, layout = fast.layout.world_corners(), fast.layout
    frame, rows, points, cos = _in_front(layout, camera_T_world)
    pts = geo.transform_points(camera_T_world[:, None, None], corners[None])  # (N, M, 4, 3)
    normals = layout.world_T_marker[:, :3, 2]
    to_camera = geo.inverse(camera_T_world)[:, None, :3, 3] - layout.world_T_marker[:, :3, 3]
    facing = np.einsum("nmj,mj->nm", to_camera, normals) / np.linalg.norm(to_camera, axis=2)
    expected = np.nonzero(np.all(pts[..., 2] > 0.05, axis=2) & (facing > 0.05))
    assert np.array_equal(frame, expected[0]) and np.array_equal(rows, expected[1])
    assert np.array_equal(points, pts[frame, rows]) and np.array_equal(cos, facing[expected])
    assert 1000 < len(frame) < 0.6 * pts.shape[0] * len(layout)
    for camera in (fast.camera, Camera(fast.camera.camera_matrix, [-0.3, 0.1, 0.0, 0.0],
                                       fast.camera.width, fast.camera.height)):
        inside = _image(camera, rows, points, cos).inside
        kept = _may_be_inside(camera, points)
        assert not np.any(inside & ~kept) and inside.sum() > 300
        if np.any(camera.distortion):
            assert kept.all()
        else:  # most of those in front are outside the image, and are not projected
            assert kept.sum() < 0.7 * len(kept)
