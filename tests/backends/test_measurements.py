"""The headset buffer the level backends pair measurements with: poses and velocities at
past capture instants."""

import numpy as np

from coloc_fg import geometry as geo
from coloc_fg.backends.measurements import HeadsetBuffer

OMEGA = np.array([0.3, -0.2, 1.0])  #: rad/s, in the eye's frame
LINEAR = np.array([0.5, 0.1, 0.0])  #: m/s, in the eye's frame


def _pose(t):
    """A screw motion: constant velocity in the eye's own frame."""
    return geo.make_pose(np.eye(3), [0.2, -0.1, 1.6]) @ geo.exp(np.r_[OMEGA, LINEAR] * t)


def test_the_pose_and_velocity_between_frames():
    buffer = HeadsetBuffer()
    for t in np.arange(0.0, 1.0, 1 / 90):
        buffer.add(float(t), _pose(t))
    pose, velocity = buffer.motion_at(0.5)
    np.testing.assert_allclose(pose, _pose(0.5), atol=1e-4)
    np.testing.assert_allclose(velocity[:3], OMEGA, atol=1e-9)
    # the chord's velocity, seen from the instant's frame: within 1 % of the screw's
    np.testing.assert_allclose(velocity[3:], LINEAR, atol=0.01 * np.linalg.norm(LINEAR))
    xyz, yaw = buffer.at(0.5)
    np.testing.assert_allclose(xyz, pose[:3, 3])
    assert np.isclose(geo.wrap_angle(yaw - geo.heading(pose)), 0, atol=1e-3)


def test_outside_the_frames_or_across_a_gap_there_is_none():
    buffer = HeadsetBuffer()
    for t in (0.0, 0.01, 0.5, 0.51):
        buffer.add(t, _pose(t))
    assert buffer.motion_at(-0.1) is None and buffer.motion_at(0.3) is None
    assert buffer.motion_at(0.6) is None
    np.testing.assert_allclose(buffer.motion_at(0.0)[1][:3], OMEGA, atol=1e-9)
    single = HeadsetBuffer()
    single.add(0.0, _pose(0.0))
    pose, velocity = single.motion_at(0.0)
    np.testing.assert_array_equal(pose, _pose(0.0))
    assert not velocity.any()  # one frame: no velocity to tell
