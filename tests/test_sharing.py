import dataclasses

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.clock_sync import ClockMap, estimate_clock
from coloc_fg.config import load_config
from coloc_fg.errors import ColocError, ConfigError
from coloc_fg.sharing import (
    PacketLog,
    RemoteView,
    RenderMethod,
    SharingSpec,
    render,
    sender_velocity,
)
from coloc_fg.sim.network import PRESETS, DeviceClock, deliver, send_slots, simulate_pings

OFFSET_S = 5.0  # sender clock minus receiver clock
RATE = 100.0
V = np.array([0.8, -0.3, 0.0])  # m/s
YAW_RATE = 0.5  # rad/s


def _linear(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses (N, 3, 4, 4) of three bodies moving at constant velocity and yaw rate (the hands
    a fixed world offset from the head), and their velocities (N, 3, 6)."""
    base = geo.pose_from_xyz_yaw(np.outer(t, V) + [1.0, 2.0, 1.7], YAW_RATE * t)
    poses = np.stack([base, geo.make_pose(np.eye(3), [0.2, 0.3, -0.4]) @ base,
                      geo.make_pose(np.eye(3), [0.2, -0.3, -0.4]) @ base], axis=1)
    vel = np.zeros((len(t), 3, 6))
    vel[:, :, :3] = V
    vel[:, :, 5] = YAW_RATE
    return poses, vel


def _log(t: np.ndarray, link, seed: int = 0, with_velocity: bool = True):
    sent = send_slots(t, link.rate_hz)
    arrival = deliver(t[sent], link, np.random.default_rng(seed))
    ok = np.isfinite(arrival)
    poses, vel = _linear(t[sent][ok])
    if not with_velocity:
        vel[:] = np.nan
    return PacketLog(arrival[ok], t[sent][ok] + OFFSET_S, poses, vel)


T = np.arange(int(20 * RATE)) / RATE
EXACT = ClockMap.exact(OFFSET_S)
STEADY = dataclasses.replace(PRESETS["ideal"], latency_ms=25.0, rate_hz=50.0)


def test_newest_renders_the_newest_packet_after_the_latency():
    log = _log(T, STEADY)
    out = render(log, EXACT, T, RenderMethod.NEWEST, SharingSpec())
    assert np.isnan(out[:3]).all()
    # at t the newest packet was captured at the last 50 Hz slot at or before t - 25 ms
    want = _linear(np.floor((T[3:] - 0.025) * 50) / 50)[0]
    np.testing.assert_allclose(out[3:], want, atol=1e-12)


@pytest.mark.parametrize("method", [RenderMethod.EXTRAPOLATE, RenderMethod.KALMAN])
def test_prediction_is_exact_on_uniform_motion(method):
    out = render(_log(T, STEADY), EXACT, T, method, SharingSpec())
    np.testing.assert_allclose(out[3:], _linear(T[3:])[0], atol=1e-9)


def test_interpolation_is_exact_on_uniform_motion_behind_its_buffer():
    spec = SharingSpec(interpolation_delay_ms=60.0)
    out = render(_log(T, STEADY), EXACT, T, RenderMethod.INTERPOLATE, spec)
    np.testing.assert_allclose(out[10:], _linear(T[10:] - 0.06)[0], atol=1e-9)


def test_dead_reckoning_stops_at_its_bound():
    log = _log(T[:200], STEADY)  # the last packet was captured at 1.98 s
    spec = SharingSpec(max_extrapolation_ms=100.0)
    late = np.array([5.0])
    out = render(log, EXACT, late, RenderMethod.EXTRAPOLATE, spec)
    np.testing.assert_allclose(out[0], _linear(np.array([1.98 + 0.1]))[0][0], atol=1e-9)


def test_velocities_are_differenced_when_packets_carry_none():
    log = _log(T, STEADY, with_velocity=False)
    v = log.velocities()
    np.testing.assert_allclose(v[1:, 0, :3], np.broadcast_to(V, v[1:, 0, :3].shape), atol=1e-9)
    np.testing.assert_allclose(v[1:, :, 5], YAW_RATE, atol=1e-9)
    assert np.all(v[0] == 0.0)


def test_prediction_beats_the_newest_packet_on_curved_motion_and_is_smoother():
    """On a 0.25 Hz circle of 1 m with the lan preset's jitter and loss, seeded."""
    link = PRESETS["lan"]
    sent = send_slots(T, link.rate_hz)
    arrival = deliver(T[sent], link, np.random.default_rng(3))
    ok = np.isfinite(arrival)
    w = 2 * np.pi * 0.25

    def circle(t):
        pos = np.stack([np.cos(w * t), np.sin(w * t), np.full_like(t, 1.7)], axis=1)
        return np.repeat(geo.pose_from_xyz_yaw(pos, w * t)[:, None], 3, axis=1)

    vel = np.zeros((ok.sum(), 3, 6))
    ts = T[sent][ok]
    vel[:, :, 0], vel[:, :, 1], vel[:, :, 5] = (-w * np.sin(w * ts))[:, None], (
        w * np.cos(w * ts))[:, None], w
    log = PacketLog(arrival[ok], ts + OFFSET_S, circle(ts), vel)
    truth = circle(T)[:, 0, :3, 3]
    err = {m: np.sqrt(np.mean(np.sum((render(log, EXACT, T, m, SharingSpec())[100:, 0, :3, 3]
                                       - truth[100:]) ** 2, axis=1))) for m in RenderMethod}
    assert err[RenderMethod.NEWEST] > 0.02  # 25 ms at 1.6 m/s
    assert err[RenderMethod.EXTRAPOLATE] < 0.1 * err[RenderMethod.NEWEST]
    assert err[RenderMethod.KALMAN] < 0.1 * err[RenderMethod.NEWEST]
    assert err[RenderMethod.INTERPOLATE] == pytest.approx(0.1 * 2 * np.pi * 0.25, rel=0.1)


@pytest.mark.parametrize("method", list(RenderMethod))
def test_rendering_is_causal(method):
    """A frame rendered from the whole log equals the frame rendered from the packets (and
    pings) that had arrived by then."""
    link = dataclasses.replace(PRESETS["congested_wifi"], stall_per_min=10.0)
    log = _log(T, link, seed=5, with_velocity=False)
    me, other = DeviceClock(0.0), DeviceClock(OFFSET_S, 15.0)
    pings = simulate_pings((0.0, 20.0), 1.0, link, me, other, np.random.default_rng(6))
    clock = estimate_clock(pings, log.capture_s, log.arrival_s)
    whole = render(log, clock, T, method, SharingSpec())
    for f in range(0, len(T), 97):
        n = int(np.searchsorted(log.arrival_s, T[f], side="right"))
        part = PacketLog(log.arrival_s[:n], log.capture_s[:n], log.poses[:n],
                         log.velocity[:n])
        seen = pings.t4_s <= T[f]
        clock_then = estimate_clock(pings[: int(seen.sum())], part.capture_s, part.arrival_s)
        np.testing.assert_array_equal(render(part, clock_then, T[f:f + 1], method,
                                             SharingSpec())[0], whole[f])


@pytest.mark.parametrize("method", list(RenderMethod))
def test_a_live_view_renders_what_the_whole_log_renders(method):
    link = PRESETS["congested_wifi"]
    log = _log(T, link, seed=7, with_velocity=False)
    me, other = DeviceClock(0.0), DeviceClock(OFFSET_S, -20.0)
    pings = simulate_pings((0.0, 20.0), 2.0, link, me, other, np.random.default_rng(8))
    spec = SharingSpec(clock_window_s=5.0)
    whole = render(log, estimate_clock(pings, log.capture_s, log.arrival_s, 5.0), T, method,
                   spec)
    view = RemoteView(method, spec)
    events = sorted([(a, 0, k) for k, a in enumerate(log.arrival_s)]
                    + [(t4, 1, k) for k, t4 in enumerate(pings.t4_s)]
                    + [(t, 2, k) for k, t in enumerate(T)])
    for _, kind, k in events:
        if kind == 0:
            view.receive(log.arrival_s[k], log.capture_s[k], log.poses[k], None)
        elif kind == 1:
            view.ping(pings.t1_s[k], pings.t2_s[k], pings.t3_s[k], pings.t4_s[k])
        elif k % 13 == 0:
            np.testing.assert_allclose(view.render(T[k]), whole[k], atol=1e-12, rtol=0)
    assert len(view._packets) < 0.2 * len(log)  # it keeps a window, not the whole log


def test_sender_velocity_turns_tracking_velocity_into_the_world():
    t = np.arange(200) / 100.0
    track_T_body = geo.pose_from_xyz_yaw(np.outer(t, [0.5, 0.0, 0.0]), 0.2 * t)
    world_T_track = np.repeat(geo.pose_from_xyz_yaw([[3.0, 1.0, 0.0]], [np.pi / 2]), 200, 0)
    v = sender_velocity(t, world_T_track, track_T_body)
    np.testing.assert_allclose(v[2:, :3], np.broadcast_to([0.0, 0.5, 0.0], (198, 3)),
                               atol=1e-9)
    np.testing.assert_allclose(v[2:, 5], 0.2, atol=1e-9)
    assert np.all(v[:2] == 0)


def test_bad_packets_and_settings_are_refused():
    with pytest.raises(ColocError, match="needs stamps"):
        PacketLog(np.zeros(2), np.zeros(2), np.zeros((2, 2, 4, 4)), np.zeros((2, 3, 6)))
    with pytest.raises(ColocError, match="finite"):
        PacketLog(np.array([np.nan]), np.zeros(1), np.tile(np.eye(4), (1, 3, 1, 1)),
                  np.zeros((1, 3, 6)))
    with pytest.raises(ConfigError, match="sharing.method: expected one of 'newest'"):
        load_config(None, ["sharing.method=warp"])
    with pytest.raises(ConfigError, match="sharing: max_extrapolation_ms must be in"):
        load_config(None, ["sharing.max_extrapolation_ms=-1"])
    view = RemoteView(RenderMethod.KALMAN)
    assert np.isnan(view.render(0.0)).all()
