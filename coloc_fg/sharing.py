"""Pose sharing among users: what a receiver renders of a remote user from the packets it got.

As in the paper, every client is also a server: each user sends its displayed head and hand
poses (world frame) with its clock's capture stamp and its velocity; a receiver renders every
other user at each of its frames by one of four methods (``sharing.method``):

``newest``       the pose of the newest packet received (by capture stamp), as the paper does
``interpolate``  snapshot interpolation behind a jitter buffer, as networked games do: the pose
                 the sender had ``interpolation_delay_ms`` before now (sender clock), between
                 the two packets around it; smooth, and that much late. When the buffer runs
                 dry it extrapolates from the newest packet
``extrapolate``  dead reckoning: the newest packet moved on by its velocity to now, for at most
                 ``max_extrapolation_ms``
``kalman``       a constant-acceleration Kalman filter per remote body (position; white-jerk
                 process noise), updated with each packet's position and velocity at its
                 capture stamp and predicted to now (bounded like ``extrapolate``); rotations
                 are dead-reckoned

"Now" is the receiver's frame time mapped onto the sender's clock by
:mod:`coloc_fg.clock_sync`. Everything here works on received packets (:class:`PacketLog`,
or :class:`RemoteView` one packet at a time), not on the simulator: live packets, a recorded
trace (:mod:`coloc_fg.io.packet_trace`) and the simulated network
(:mod:`coloc_fg.sim.network`) all go through it.
"""

from __future__ import annotations

import bisect
import enum
import functools
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from . import geometry as geo
from .clock_sync import ClockMap, PingLog, fit_latest
from .errors import ColocError

FloatArray = geo.FloatArray
BODIES = ("head", "left_hand", "right_hand")


class RenderMethod(enum.StrEnum):
    NEWEST = "newest"
    INTERPOLATE = "interpolate"
    EXTRAPOLATE = "extrapolate"
    KALMAN = "kalman"


@dataclass(frozen=True)
class SharingSpec:
    """How receivers render remote users (the ``sharing`` of a config)."""

    #: the best of the four here (configs/sweeps/network.yaml, README "Remote users")
    method: RenderMethod = RenderMethod.KALMAN
    #: methods evaluated beside it on the same packets (metrics ``<name>@<method>``)
    compare: list[RenderMethod] = field(default_factory=lambda: list(RenderMethod))
    ping_hz: float = 1.0  #: clock-sync pings per second to each sender
    clock_window_s: float = 240.0  #: the pings an offset and drift are fitted to
    max_extrapolation_ms: float = 150.0  #: dead reckoning stops this far past a packet
    interpolation_delay_ms: float = 100.0  #: the jitter buffer (Source engine's cl_interp)
    #: sigma of the white jerk [m/s^3/sqrt(Hz)] (chosen among 1-1000 on seed 0 of the
    #: multi-user scenario, lan and congested_wifi)
    kalman_jerk: float = 3.0
    kalman_position_sigma_m: float = 0.001  #: noise of a packet's position
    kalman_velocity_sigma_mps: float = 0.05  #: noise of a packet's velocity

    def __post_init__(self) -> None:
        for name, low, high in (("ping_hz", 0.01, 100.0), ("clock_window_s", 1.0, 3600.0),
                                ("max_extrapolation_ms", 0.0, 10_000.0),
                                ("interpolation_delay_ms", 0.0, 10_000.0),
                                ("kalman_jerk", 1e-3, 1e4),
                                ("kalman_position_sigma_m", 1e-6, 1.0),
                                ("kalman_velocity_sigma_mps", 1e-6, 10.0)):
            if not low <= getattr(self, name) <= high:
                raise ValueError(f"{name} must be in [{low:g}, {high:g}], got "
                                 f"{getattr(self, name)}")


@dataclass(frozen=True)
class PacketLog:
    """The pose packets a receiver got from one sender, in arrival order.

    ``arrival_s`` (M,) on the receiver's clock; ``capture_s`` (M,) on the sender's; ``poses``
    (M, B, 4, 4) world poses of the ``bodies``; ``velocity`` (M, B, 6) the sender's linear
    [m/s] and angular [rad/s] velocity (world frame), NaN where a packet carried none (then
    it is taken from the packet before).
    """

    arrival_s: FloatArray
    capture_s: FloatArray
    poses: FloatArray
    velocity: FloatArray
    bodies: tuple[str, ...] = BODIES

    def __post_init__(self) -> None:
        a, c = np.asarray(self.arrival_s, float), np.asarray(self.capture_s, float)
        p, v = np.asarray(self.poses, float), np.asarray(self.velocity, float)
        m, b = len(a), len(self.bodies)
        if a.shape != (m,) or c.shape != (m,) or p.shape != (m, b, 4, 4) or \
                v.shape != (m, b, 6):
            raise ColocError(f"a packet log of {m} packets and {b} bodies needs stamps (M,), "
                             f"poses (M, {b}, 4, 4), velocities (M, {b}, 6); got "
                             f"{c.shape}, {p.shape}, {v.shape}")
        if not (np.all(np.isfinite(a)) and np.all(np.isfinite(c)) and np.all(np.isfinite(p))):
            raise ColocError("a packet log's stamps and poses must be finite")
        order = np.argsort(a, kind="stable")
        for name, arr in (("arrival_s", a), ("capture_s", c), ("poses", p), ("velocity", v)):
            object.__setattr__(self, name, arr[order])

    def __len__(self) -> int:
        return len(self.arrival_s)

    def newest(self) -> np.ndarray:
        """For each packet (arrival order), the newest by capture stamp among it and those
        before it."""
        c = self.capture_s
        is_new = c >= np.maximum.accumulate(c) if len(c) else np.zeros(0, bool)
        return np.maximum.accumulate(np.where(is_new, np.arange(len(c)), 0))

    def velocities(self) -> FloatArray:
        """The velocities, those a packet lacked differenced from the newest packet before it
        (zero for the first)."""
        v = self.velocity.copy()
        missing = np.flatnonzero(~np.all(np.isfinite(v), axis=(1, 2)))
        newest = self.newest()
        for k in missing:
            j = newest[k - 1] if k > 0 else k
            dt = self.capture_s[k] - self.capture_s[j]
            if j == k or dt <= 0:
                v[k] = 0.0
                continue
            v[k] = twist_between(self.poses[j], self.poses[k], dt)
        return v


def twist_between(a: FloatArray, b: FloatArray, dt: FloatArray | float) -> FloatArray:
    """The velocity (..., 6) that takes poses ``a`` to ``b`` (..., 4, 4) in ``dt`` seconds:
    linear [m/s] and angular [rad/s], both in the poses' parent frame."""
    dt = np.asarray(dt, dtype=float)[..., None]
    rel = b[..., :3, :3] @ np.swapaxes(a[..., :3, :3], -1, -2)
    ang = Rotation.from_matrix(rel.reshape(-1, 3, 3)).as_rotvec().reshape(rel.shape[:-1])
    return np.concatenate([(b[..., :3, 3] - a[..., :3, 3]) / dt, ang / dt], axis=-1)


def sender_velocity(stamps_s: FloatArray, world_T_track: FloatArray, track_T_body: FloatArray,
                    baseline_s: float = 0.02) -> FloatArray:
    """The velocity (N, 6) a headset sends with a body's pose: linear [m/s] and angular
    [rad/s], world frame. Its tracking-space velocity over the last ``baseline_s`` (a backward
    difference, as a runtime reports it from its recent poses), turned into the world by the
    current alignment, so that a correction step is not taken for motion. Zero on the first
    frames."""
    stamps_s = np.asarray(stamps_s, dtype=float)
    n = len(stamps_s)
    k = max(1, int(round(baseline_s / np.median(np.diff(stamps_s))))) if n > 1 else 1
    out = np.zeros((n, 6))
    if n <= k:
        return out
    track = twist_between(track_T_body[:-k], track_T_body[k:], stamps_s[k:] - stamps_s[:-k])
    rot = world_T_track[k:, :3, :3]
    out[k:, :3] = np.einsum("nij,nj->ni", rot, track[:, :3])
    out[k:, 3:] = np.einsum("nij,nj->ni", rot, track[:, 3:])
    return out


def dead_reckon(poses: FloatArray, velocity: FloatArray, dt: FloatArray) -> FloatArray:
    """Poses (..., 4, 4) moved on by their velocities (..., 6) for ``dt`` (...) seconds."""
    dt = np.asarray(dt, dtype=float)[..., None]
    rot = Rotation.from_rotvec((velocity[..., 3:] * dt).reshape(-1, 3)).as_matrix()
    out = poses.copy()
    out[..., :3, :3] = rot.reshape(*poses.shape[:-2], 3, 3) @ poses[..., :3, :3]
    out[..., :3, 3] = poses[..., :3, 3] + velocity[..., :3] * dt
    return out


@functools.lru_cache(maxsize=256)
def _model_cached(dt_us: int, q: float) -> tuple[FloatArray, FloatArray]:
    from filterpy.common import Q_continuous_white_noise  # heavy: imported when used

    dt = dt_us * 1e-6
    f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    return f, Q_continuous_white_noise(3, dt, q)


def _model(dt: float, q: float) -> tuple[FloatArray, FloatArray]:
    """Transition and process noise over ``dt`` (to the microsecond: packets come at a few
    intervals, so these are computed once each)."""
    return _model_cached(int(round(dt * 1e6)), q)


class KalmanTrack:
    """A constant-acceleration filter per axis of every body of one sender. The model and the
    measurement times are the same for every axis and body, so they share one covariance and
    gain: the state is (3, 3 B), rows position, velocity, acceleration. filterpy supplies the
    prediction and the white-jerk process noise; its ``update`` takes one column, so the
    shared-gain update is written out here."""

    def __init__(self, spec: SharingSpec, n_bodies: int) -> None:
        from filterpy.kalman import predict  # heavy: imported when used

        self._predict = predict
        self.q = spec.kalman_jerk ** 2
        self.r = np.diag([spec.kalman_position_sigma_m ** 2,
                          spec.kalman_velocity_sigma_mps ** 2])
        self.x = np.zeros((3, 3 * n_bodies))
        self.p = np.diag([1.0, 1.0, 100.0])
        self.t: float | None = None

    def step(self, capture_s: float, positions: FloatArray, velocity: FloatArray) -> bool:
        """Take a packet (positions (B, 3), velocity (B, 3)); False if it is stale."""
        z = np.stack([positions.reshape(-1), velocity.reshape(-1)])
        if self.t is None:
            self.x[:2] = z
        elif capture_s <= self.t:
            return False
        else:
            self.x, self.p = self._predict(self.x, self.p, *_model(capture_s - self.t, self.q))
        (a, b), (c, d) = (self.p[:2, :2] + self.r).tolist()  # S = H P H' + R, H = [I 0]
        gain = self.p[:, :2] @ (np.array([[d, -b], [-c, a]]) / (a * d - b * c))
        self.x = self.x + gain @ (z - self.x[:2])
        self.p = self.p - gain @ self.p[:2]
        self.t = capture_s
        return True


def _kalman_states(log: PacketLog, velocity: FloatArray, spec: SharingSpec) -> FloatArray:
    """The filter's state (3, 3 B) after each packet (arrival order; a stale one leaves it)."""
    track = KalmanTrack(spec, len(log.bodies))
    out = np.empty((len(log), 3, 3 * len(log.bodies)))
    for k in range(len(log)):
        track.step(log.capture_s[k], log.poses[k, :, :3, 3], velocity[k, :, :3])
        out[k] = track.x
    return out


def _brackets(log: PacketLog, count: np.ndarray, target_s: FloatArray
              ) -> tuple[np.ndarray, np.ndarray]:
    """Per frame, the packets (received by then) just before and after ``target_s`` on the
    sender's clock (-1: none)."""
    lower = np.full(len(target_s), -1)
    upper = np.full(len(target_s), -1)
    caps: list[float] = []
    ids: list[int] = []
    arrived = 0
    for f, (n, target) in enumerate(zip(count, target_s, strict=True)):
        while arrived < n:
            pos = bisect.bisect_right(caps, log.capture_s[arrived])
            caps.insert(pos, float(log.capture_s[arrived]))
            ids.insert(pos, arrived)
            arrived += 1
        if not caps or not np.isfinite(target):
            continue
        pos = bisect.bisect_right(caps, target)
        lower[f] = ids[pos - 1] if pos > 0 else -1
        upper[f] = ids[pos] if pos < len(caps) else -1
    return lower, upper


def render(log: PacketLog, clock: ClockMap, stamps_s: FloatArray, method: RenderMethod,
           spec: SharingSpec, kalman_states: FloatArray | None = None) -> FloatArray:
    """The sender's bodies (N, B, 4, 4) as rendered at receiver-clock ``stamps_s`` (N,) from
    the packets arrived by each; NaN before the first packet (or clock estimate).

    Causal: a frame's pose depends only on the packets and pings that arrived before it.
    ``kalman_states`` (M, 3, 3 B): the filter's state after each packet, if it ran already."""
    stamps_s = np.asarray(stamps_s, dtype=float)
    out = np.full((len(stamps_s), len(log.bodies), 4, 4), np.nan)
    count = np.searchsorted(log.arrival_s, stamps_s, side="right")
    has = count > 0
    if not has.any():
        return out
    newest = log.newest()[np.maximum(count, 1) - 1]
    if method == RenderMethod.NEWEST:
        out[has] = log.poses[newest[has]]
        return out
    now = clock.to_sender(stamps_s)
    has &= np.isfinite(now)
    velocity = log.velocities()
    most = spec.max_extrapolation_ms / 1000.0
    if method == RenderMethod.INTERPOLATE:
        target = now - spec.interpolation_delay_ms / 1000.0
        lower, upper = _brackets(log, count, np.where(has, target, np.nan))
        both = has & (lower >= 0) & (upper >= 0)
        lo, up = lower[both], upper[both]
        alpha = (target[both] - log.capture_s[lo]) / (log.capture_s[up] - log.capture_s[lo])
        out[both] = geo.interpolate_pairs(log.poses[lo], log.poses[up], alpha[:, None])
        dry = has & (lower >= 0) & (upper < 0)  # the buffer ran dry: dead-reckon
        k = lower[dry]
        out[dry] = dead_reckon(log.poses[k], velocity[k], np.broadcast_to(
            np.clip(target[dry] - log.capture_s[k], 0.0, most)[:, None], k.shape + (
                len(log.bodies),)))
        early = has & (lower < 0) & (upper >= 0)  # before the oldest packet: hold that
        out[early] = log.poses[upper[early]]
        return out
    k = newest[has]
    dt = np.clip(now[has] - log.capture_s[k], 0.0, most)[:, None]
    dt_b = np.broadcast_to(dt, (len(k), len(log.bodies)))
    out[has] = dead_reckon(log.poses[k], velocity[k], dt_b)
    if method == RenderMethod.KALMAN:
        states = _kalman_states(log, velocity, spec) if kalman_states is None \
            else kalman_states
        x = states[k]  # (n, 3, 3 B)
        pos = x[:, 0] + x[:, 1] * dt + 0.5 * x[:, 2] * dt ** 2
        out[has, :, :3, 3] = pos.reshape(len(k), len(log.bodies), 3)
    return out


class RemoteView:
    """A live receiver's view of one sender: give it packets and ping replies as they arrive,
    ask it for the sender's bodies at each display time.

    It keeps the packets of the last ``keep_s`` (and the newest two, whatever their age), the
    pings of the clock window and the filter's state, and renders with :func:`render`: the
    same poses as :func:`render` over the whole log, as long as no gap in the packets is
    longer than ``keep_s``. A packet without a velocity gets one differenced from the newest
    before it, as :meth:`PacketLog.velocities` does."""

    def __init__(self, method: RenderMethod, spec: SharingSpec | None = None,
                 bodies: tuple[str, ...] = BODIES, keep_s: float = 2.0) -> None:
        self.method, self.spec, self.bodies = method, spec or SharingSpec(), bodies
        self.keep_s = max(keep_s, (self.spec.interpolation_delay_ms
                                   + self.spec.max_extrapolation_ms) / 1000.0 + 0.5)
        self._packets: list[tuple[float, float, FloatArray, FloatArray, FloatArray]] = []
        self._pings: list[tuple[float, float, float, float]] = []
        self._clock = (np.array([]), np.array([]), np.array([]))
        self._bound = -np.inf
        self._track = KalmanTrack(self.spec, len(bodies))

    def receive(self, arrival_s: float, capture_s: float, poses: FloatArray,
                velocity: FloatArray | None = None) -> None:
        """A pose packet: ``poses`` (B, 4, 4), ``velocity`` (B, 6) or None."""
        poses = np.asarray(poses, dtype=float)
        if velocity is None or not np.all(np.isfinite(velocity)):
            newest = max(self._packets, key=lambda p: p[1], default=None)
            velocity = np.zeros((len(self.bodies), 6))
            if newest is not None and capture_s > newest[1]:
                velocity = twist_between(newest[2], poses, capture_s - newest[1])
        self._track.step(capture_s, poses[:, :3, 3], np.asarray(velocity)[:, :3])
        self._packets.append((arrival_s, capture_s, poses, np.asarray(velocity, float),
                              self._track.x.copy()))
        if not self._pings:
            self._bound = max(self._bound, capture_s - arrival_s)
            self._clock = (np.array([arrival_s]), np.array([self._bound]), np.zeros(1))
        newest_two = sorted(self._packets, key=lambda p: p[1])[-2:]
        self._packets = [p for p in self._packets
                         if p[0] >= arrival_s - self.keep_s or any(p is q for q in newest_two)]

    def ping(self, t1_s: float, t2_s: float, t3_s: float, t4_s: float) -> None:
        """A ping's reply (t1, t4 on this clock, t2, t3 on the sender's)."""
        self._pings = [p for p in self._pings if p[3] >= t4_s - self.spec.clock_window_s]
        self._pings.append((t1_s, t2_s, t3_s, t4_s))
        offset, drift = fit_latest(PingLog(*map(np.array, zip(*self._pings, strict=True))),
                                   self.spec.clock_window_s)
        self._clock = (np.array([t4_s]), np.array([offset]), np.array([drift]))

    def render(self, local_s: float) -> FloatArray:
        """The sender's bodies (B, 4, 4) at receiver-clock time ``local_s`` (NaN: none yet)."""
        if not self._packets:
            return np.full((len(self.bodies), 4, 4), np.nan)
        a, c, p, v, x = zip(*self._packets, strict=True)
        log = PacketLog(np.array(a), np.array(c), np.stack(p), np.stack(v), self.bodies)
        order = np.argsort(np.array(a), kind="stable")
        return render(log, ClockMap(*self._clock), np.array([local_s]), self.method,
                      self.spec, np.stack(x)[order])[0]
