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
            assert np.array_equal(view.world_xyz, image[0])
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
            assert np.array_equal(view.world_xyz, image[0])


def test_no_observations_have_no_corners():
    corners = Corners.from_images([], FOCAL)
    assert len(corners) == 0 and len(corners.take(slice(0, 0))) == 0


@pytest.mark.parametrize("change, message", [
    (dict(offsets=[0, 5, 3]), "non-decreasing"),
    (dict(offsets=[1, 2]), "non-decreasing"),
    (dict(world_xyz=np.zeros((3, 3))), r"expected \(4, 3\) world points"),
    (dict(normalised=np.full((4, 2), np.nan)), "finite"),
    (dict(focal_px=[800.0]), "focal_px"),
])
def test_bad_corners_are_refused(change, message):
    fields = dict(offsets=[0, 4], world_xyz=np.zeros((4, 3)), normalised=np.zeros((4, 2)),
                  focal_px=FOCAL)
    with pytest.raises(ValueError, match=message):
        Corners(**{**fields, **change})
