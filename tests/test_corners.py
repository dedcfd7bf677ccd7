"""The corners behind a stream's marker measurements: rows kept, sliced and checked."""

import numpy as np
import pytest

from coloc_fg.corners import Corners

FOCAL = np.array([800.0, 800.0])


def _corners():
    rng = np.random.default_rng(0)
    images = [None, (rng.normal(size=(8, 3)), rng.normal(size=(8, 2))), None,
              (rng.normal(size=(4, 3)), rng.normal(size=(4, 2)))]
    return images, Corners.from_images(images, FOCAL)


def test_each_observation_keeps_its_own_corners():
    images, corners = _corners()
    assert len(corners) == 4 and corners.offsets.tolist() == [0, 0, 8, 8, 12]
    for k, image in enumerate(images):
        view = corners.view(k)
        if image is None:
            assert view is None
        else:
            assert np.array_equal(view.points_xyz, image[0])
            assert np.array_equal(view.normalised, image[1])
            assert np.array_equal(view.focal_px, FOCAL)


@pytest.mark.parametrize("index", [slice(1, 4), slice(0, 0), slice(3, 4),
                                   np.array([True, False, False, True]), np.array([3, 1])])
def test_a_selection_keeps_the_rows_it_picks(index):
    images, corners = _corners()
    picked = corners.take(index)
    rows = np.arange(4)[index]
    assert len(picked) == len(rows)
    for k, row in enumerate(rows):
        view, image = picked.view(k), images[row]
        assert (view is None) == (image is None)
        if image is not None:
            assert np.array_equal(view.points_xyz, image[0])


def test_no_observations_have_no_corners():
    corners = Corners.from_images([], FOCAL)
    assert len(corners) == 0 and len(corners.take(slice(0, 0))) == 0


@pytest.mark.parametrize("change, message", [
    (dict(offsets=[0, 5, 3]), "non-decreasing"),
    (dict(offsets=[1, 2]), "non-decreasing"),
    (dict(points_xyz=np.zeros((3, 3))), r"expected \(4, 3\) points"),
    (dict(normalised=np.full((4, 2), np.nan)), "finite"),
    (dict(focal_px=[800.0]), "focal_px"),
    (dict(cameras=np.tile(np.eye(4), (2, 1, 1))), "come together"),
    (dict(camera=np.zeros(4, int)), "come together"),
    (dict(cameras=np.eye(4), camera=np.zeros(4, int)), r"expected finite \(C, 4, 4\)"),
    (dict(cameras=np.tile(np.eye(4), (2, 1, 1)), camera=np.array([0, 1, 2, 0])),
     "indices into 2 cameras"),
    (dict(cameras=np.tile(np.eye(4), (2, 1, 1)), camera=np.zeros(3, int)),
     r"expected \(4,\) indices"),
])
def test_bad_corners_are_refused(change, message):
    fields = dict(offsets=[0, 4], points_xyz=np.zeros((4, 3)), normalised=np.zeros((4, 2)),
                  focal_px=FOCAL)
    with pytest.raises(ValueError, match=message):
        Corners(**{**fields, **change})


def test_fixed_cameras_go_with_each_corner_through_a_selection():
    """Corners that fixed cameras saw: each view has the camera of each corner (its index and
    its ``camera_T_world``), also after a selection."""
    rng = np.random.default_rng(1)
    cameras = np.array([np.eye(4), np.eye(4), np.eye(4)])
    cameras[:, :3, 3] = rng.normal(size=(3, 3))
    images = [(rng.normal(size=(8, 3)), rng.normal(size=(8, 2)), np.repeat([2, 0], 4)), None,
              (rng.normal(size=(4, 3)), rng.normal(size=(4, 2)), np.full(4, 1))]
    corners = Corners.from_images(images, FOCAL, cameras)
    for picked, rows in ((corners, [0, 1, 2]), (corners.take(np.array([2, 0])), [2, 0])):
        for k, row in enumerate(rows):
            view, image = picked.view(k), images[row]
            if image is None:
                assert view is None
                continue
            assert np.array_equal(view.camera, image[2])
            assert np.array_equal(view.camera_T_world, cameras[image[2]])
            assert np.array_equal(view.points_xyz, image[0])
    assert Corners.from_images([None], FOCAL, cameras).camera.shape == (0,)
    assert _corners()[1].view(1).camera_T_world is None
