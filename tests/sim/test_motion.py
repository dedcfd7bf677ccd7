"""The paper's motions: shape, speed, turns, room bounds, fist bumps."""

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.motion import head_and_hands
from coloc_fg.sim.paths import ROOM_HALF_SIZE_M, calibration_path, sample_path
from coloc_fg.sim.walk import CALIBRATION_LOOK, WalkParams
from coloc_fg.trajectory import Trajectory


@pytest.fixture(scope="module")
def runs():
    return {name: simulate(name, SimConfig(), seed=2) for name in ("line", "patrol", "circle")}


@pytest.mark.parametrize("name", ["line", "patrol", "circle"])
def test_stays_in_the_room_at_eye_height(runs, name):
    eye = runs[name].users[0].truth.world_T_eye
    assert np.all(np.abs(eye.positions[:, :2]) < ROOM_HALF_SIZE_M)
    height = runs[name].users[0].truth.eye_height_m
    assert 1.6 <= height <= 1.8
    assert np.all(np.abs(eye.positions[:, 2] - height) < 0.08)


@pytest.mark.parametrize("name", ["line", "patrol"])
def test_walking_speed_and_acceleration_are_human(runs, name):
    eye = runs[name].users[0].truth.world_T_eye
    dt = np.diff(eye.stamps)
    # the torso's speed: smooth the step sway out over one second
    xy = eye.positions[:, :2]
    k = 100
    smooth = np.convolve(xy[:, 0], np.ones(k) / k, "valid"), np.convolve(xy[:, 1],
                                                                         np.ones(k) / k, "valid")
    speed = np.hypot(np.diff(smooth[0]), np.diff(smooth[1])) / dt[0]
    moving = speed > 0.3
    assert 0.8 < np.median(speed[moving]) < 1.1
    assert speed.max() < 1.3
    acc = np.abs(np.diff(speed)) / dt[0]
    assert np.percentile(acc, 99) < 1.5  # m/s^2


def test_line_turns_180_degrees_twice_per_repetition(runs):
    eye = runs["line"].users[0].truth.world_T_eye
    x = eye.positions[:, 0]
    # ten times to each end and back
    ends = np.flatnonzero(np.diff(np.sign(x - 2.3)) > 0)
    assert len(ends) == 10
    # facing the direction of travel: heading agrees with the velocity sign
    vx = np.gradient(x, eye.stamps)
    fast = np.abs(vx) > 0.5
    heading_x = np.cos(eye.yaw[fast])
    assert np.mean(np.sign(heading_x) == np.sign(vx[fast])) > 0.99


def test_patrol_faces_travel_and_turns_by_90(runs):
    eye = runs["patrol"].users[0].truth.world_T_eye
    v = np.gradient(eye.positions[:, :2], eye.stamps, axis=0)
    fast = np.linalg.norm(v, axis=1) > 0.5
    travel = np.arctan2(v[fast, 1], v[fast, 0])
    diff = np.angle(np.exp(1j * (eye.yaw[fast] - travel)))
    assert np.degrees(np.median(np.abs(diff))) < 6.0
    # 40 corners in 10 laps: the unwrapped heading turns by 10 full circles
    total = np.unwrap(eye.yaw)[-1] - np.unwrap(eye.yaw)[0]
    assert np.degrees(total) == pytest.approx(3600, abs=30)


def test_circle_faces_its_centre(runs):
    eye = runs["circle"].users[0].truth.world_T_eye
    to_centre = -eye.positions[:, :2]
    diff = np.angle(np.exp(1j * (eye.yaw - np.arctan2(to_centre[:, 1], to_centre[:, 0]))))
    assert np.degrees(np.median(np.abs(diff))) < 6.0
    angle = np.unwrap(np.arctan2(eye.positions[:, 1], eye.positions[:, 0]))
    assert np.degrees(angle[-1] - angle[0]) == pytest.approx(3600, abs=10)


def test_head_motion_is_there():
    eye = simulate("patrol", SimConfig(repetitions=1), seed=0).users[0].truth.world_T_eye
    z = eye.positions[:, 2]
    walking = eye.stamps > 5
    assert 0.01 < np.std(z[walking]) * np.sqrt(2) < 0.04  # bob of ~2 cm amplitude
    roll, pitch = eye.roll_pitch
    assert 2 < np.degrees(np.mean(pitch)) < 15  # looking a little down
    assert np.degrees(np.std(pitch)) > 1.0


def test_multi_user_fist_bumps_meet_at_the_centre():
    sc = simulate("multi_user", SimConfig(), seed=0)
    assert len(sc.users) == 2
    assert len(sc.fistbump_stamps) == 4
    a, b = sc.users
    for t in sc.fistbump_stamps:
        ra = a.truth.world_T_rhand.interpolate([t]).positions[0]
        rb = b.truth.world_T_rhand.interpolate([t]).positions[0]
        assert np.linalg.norm(ra - rb) == pytest.approx(0.08, abs=0.01)  # fists touching
        assert np.linalg.norm(ra[:2]) < 0.1
        ha = a.truth.world_T_eye.interpolate([t]).positions[0]
        hb = b.truth.world_T_eye.interpolate([t]).positions[0]
        assert 0.7 < np.linalg.norm(ha - hb) < 1.2
    # distinct paths, with turns of up to 90 degrees away from the meetings
    assert np.mean(np.linalg.norm(a.truth.world_T_eye.positions
                                  - b.truth.world_T_eye.positions, axis=1)) > 1.0
    # both hands of every user exist and sit below the head
    for user in sc.users:
        for hand in (user.truth.world_T_lhand, user.truth.world_T_rhand):
            assert np.median(user.truth.world_T_eye.positions[:, 2] - hand.positions[:, 2]) > 0.3


def test_n_users_and_rate_are_configurable():
    sc = simulate("multi_user", SimConfig(n_users=3, cycles=1, rate_hz=72.0), seed=1)
    assert len(sc.users) == 3
    assert sc.users[0].truth.world_T_eye.rate_hz() == pytest.approx(72.0)
    with pytest.raises(ValueError, match="60, 120"):
        SimConfig(rate_hz=30.0)
    assert geo.is_rotation(sc.users[2].truth.world_T_rhand.rotations).all()


def test_duration_option_cuts_exactly():
    sc = simulate("line", SimConfig(duration_s=600.0), seed=0)
    assert sc.users[0].truth.world_T_eye.duration == pytest.approx(600.0)


def test_eye_between_frames_follows_the_motion_model():
    """``BodyMotion.eye_at`` (used for the mocap's capture instants) equals the motion model
    evaluated on a 10x finer grid, as closely as SLERP between the frames does."""
    w = WalkParams(**{**WalkParams().__dict__, **CALIBRATION_LOOK})
    segments = calibration_path(2, w)
    coarse, fine = np.arange(3000) / 100.0, np.arange(30000) / 1000.0
    body = head_and_hands(sample_path(segments, coarse), 1.7, w, np.random.default_rng(0))
    ref = head_and_hands(sample_path(segments, fine), 1.7, w, np.random.default_rng(0))
    q = fine[fine <= coarse[-1]]
    slerp = Trajectory(coarse, body.world_T_eye).interpolate(q).poses
    for poses in (body.eye_at(q), slerp):
        d = geo.inverse(ref.world_T_eye[: len(q)]) @ poses
        assert np.abs(d[:, :3, 3]).max() < 2e-4  # 0.2 mm (the step phase differs slightly)
        assert np.degrees(geo.rotation_angle(d)).max() < 0.01
    np.testing.assert_allclose(body.eye_at(coarse), body.world_T_eye, atol=1e-12)
    with pytest.raises(ValueError, match="within"):
        body.eye_at([coarse[-1] + 0.01])
