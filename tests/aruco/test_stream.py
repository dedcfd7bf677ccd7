"""A marker stream built from each image's pose: NaN where an image gave none, every figure in
its row, and the corners and detections kept alongside."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.stream import stream_of_poses
from coloc_fg.corners import Corners


def test_each_image_keeps_its_pose_and_figures_and_none_is_nan():
    pose = geo.make_pose(geo.rot_z(0.3)[:3, :3], [1.0, 2.0, 1.5])
    corners = Corners.from_images([(np.ones((4, 3)), np.zeros((4, 2))), None, None],
                                  np.array([800.0, 800.0]))
    s = stream_of_poses("camera", [0.0, 0.1, 0.2], [0.06, 0.16, 0.27],
                        [(pose, 2, False, 0.4, 0.003), (None, 1, True, 0.9, np.inf),
                         (None, 0, False, np.nan, np.inf)], corners)
    np.testing.assert_array_equal(s.world_T_body[0], pose)
    assert np.isnan(s.world_T_body[1:]).all()
    assert s.measured.tolist() == [True, False, False]
    assert s.markers.tolist() == [2, 1, 0] and s.ambiguous.tolist() == [False, True, False]
    np.testing.assert_array_equal(s.reprojection_px, [0.4, 0.9, np.nan])
    np.testing.assert_array_equal(s.position_sigma_m, [0.003, np.inf, np.inf])
    assert s.capture_stamps.dtype == float and s.arrival_stamps.tolist() == [0.06, 0.16, 0.27]
    assert s.corners is corners and s.detections is None
    with pytest.raises(ValueError, match=r"MarkerStream.corners: 3 rows for 2 observations"):
        stream_of_poses("camera", [0.0, 0.1], [0.06, 0.16],
                        [(pose, 2, False, 0.4, 0.003), (None, 0, False, np.nan, np.inf)],
                        corners)
