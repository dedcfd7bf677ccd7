"""The metrics of a session, computed with :mod:`coloc_fg.metrics` and
:mod:`coloc_fg.latency` only.

Metrics (unit), per user, over the frames from the first TRACK on:

``ate_rmse`` (m)               displayed eye vs ground truth, no alignment: the co-location error
``ate_rmse_paper`` (m)         displayed eye vs the newest reference eye pose received, the paper's
``latency_estimate`` (ms)      how far the received reference lags the displayed camera, by
                               cross-correlation, as the paper measured it
``display_latency`` (ms)       how far the displayed eye lags the true eye
``max_step_translation`` (m), ``max_step_rotation`` (deg), ``jumps`` (count)
                               per-frame steps of the applied correction (threshold: ``metrics``)
``jitter`` (m)                 RMS of the displayed position above ``metrics.jitter_cutoff_hz``
``corrections`` (count)        discrete re-alignments (CORRECT states)
``error_frames`` (count)       frames spent in ERROR
``fistbump_hand_error`` (m)    multi-user: mean over fist bumps of the error of the vector from
                               the user's own right hand to the other's, as the user sees them
``remote_head_error`` (m)      multi-user: RMS error of the vector from the user's eye to the
                               other's head, as seen (the other rendered from shared packets
                               by ``sharing.method``: :mod:`coloc_fg.sharing`)
``remote_hand_error`` (m)      multi-user: the same for the other's two hands, over all frames
``remote_jitter`` (m)          multi-user: RMS of the other's rendered head position above
                               ``metrics.jitter_cutoff_hz``
``remote_delay`` (ms)          multi-user: how far the other's rendered head lags the head the
                               other displays (by regression on its velocity; below zero: it
                               leads)
``<metric>@<method>``          the four above for each method of ``sharing.compare``
"""

from __future__ import annotations

import numpy as np

from ..clock_sync import ClockMap, estimate_clock
from ..config import ExperimentConfig, MetricsSpec
from ..errors import ColocError
from ..geometry import FloatArray
from ..latency import delay_by_regression, estimate_latency
from ..metrics import ate_paired, correction_steps, jitter, relative_vector_error, rms
from ..session import SessionResult, State
from ..sharing import BODIES, PacketLog, SharingSpec, render, sender_velocity
from ..sim import Scenario
from ..sim.network import Link
from ..trajectory import Trajectory

Metrics = dict[str, tuple[float, str]]  #: metric name -> (value, unit)


def session_metrics(res: SessionResult, world_T_eye: Trajectory, spec: MetricsSpec,
                    name: str = "user", known: np.ndarray | None = None) -> Metrics:
    """The single-user metrics of one session against the true eye (same stamps). ``known``
    (per frame): where the true eye is known; the metrics against it (``ate_rmse``,
    ``display_latency``) leave the other frames out (a recording's reference in a gap)."""
    act = res.active
    if act.sum() < 10:
        raise ColocError(f"{name}: the session never reached TRACK "
                         f"(events: {[e.target.name for e in res.events]})")
    shown = res.displayed[act]
    judged = act if known is None else act & known
    truth, shown_judged = world_T_eye[judged], res.displayed[judged]
    rec = res.received_world_T_eye[act]
    ok = np.isfinite(rec[:, 0, 3])
    received = Trajectory(shown.stamps[ok], rec[ok], "world", "reference_eye")
    steps = correction_steps(res.world_T_track[act], res.track_T_eye[act],
                             spec.perceptible_translation_m, spec.perceptible_rotation_deg)
    out = {
        "ate_rmse": (ate_paired(truth, shown_judged).rmse_m, "m"),
        "ate_rmse_paper": (ate_paired(received, shown[ok]).rmse_m if ok.any()
                           else float("nan"), "m"),
        "max_step_translation": (steps.max_translation_m, "m"),
        "max_step_rotation": (steps.max_rotation_deg, "deg"),
        "jumps": (float(steps.jumps), "count"),
        "jitter": (jitter(shown, spec.jitter_cutoff_hz), "m"),
        "corrections": (float(len(res.corrections())), "count"),
        "error_frames": (float(np.sum(res.states[act] == State.ERROR)), "count"),
    }
    for key, ref, dly in (("latency_estimate", shown, received),
                          ("display_latency", truth, shown_judged)):
        try:
            out[key] = (estimate_latency(ref, dly, signal="velocity").latency_ms, "ms")
        except ColocError:
            out[key] = (float("nan"), "ms")
    return out


def receive_links(links: dict[tuple[int, int], Link], spec: SharingSpec
                  ) -> dict[tuple[int, int], tuple[Link, ClockMap]]:
    """Each link with the receiver's estimate of the sender's clock (the same for every
    strategy: it depends on the pings and the packets' timing only)."""
    return {key: (link, estimate_clock(link.pings, link.capture_s, link.arrival_s,
                                       spec.clock_window_s)) for key, link in links.items()}


def _sent(session: SessionResult, track_T_bodies: list[FloatArray], stamps: FloatArray
          ) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """What a user sends at each frame: its displayed head and hands (N, 3, 4, 4), their
    velocities (N, 3, 6), and whether it was aligned (active) then."""
    world_T_track = session.world_T_track.poses
    poses = np.stack([session.displayed.poses]
                     + [world_T_track @ t for t in track_T_bodies[1:]], axis=1)
    velocity = np.stack([sender_velocity(stamps, world_T_track, t) for t in track_T_bodies],
                        axis=1)
    return poses, velocity, session.active


def _remote_log(link: Link, sent: tuple[FloatArray, FloatArray, np.ndarray]) -> PacketLog:
    """The packets of ``link`` a receiver renders from: those sent while the sender was
    aligned."""
    poses, velocity, active = sent
    keep = active[link.frames]
    frames = link.frames[keep]
    return PacketLog(link.arrival_s[keep], link.capture_s[keep], poses[frames],
                     velocity[frames], BODIES)


def _remote_metrics(seen: FloatArray, shown: FloatArray, me_true: FloatArray,
                    me_shown: FloatArray, other_true: list[FloatArray], stamps: FloatArray,
                    mask: np.ndarray, spec: MetricsSpec) -> tuple[FloatArray, FloatArray,
                                                                   float, float]:
    """Head and hand vector errors (per frame), jitter [m] and delay [ms] of one rendering."""
    ok = mask & np.isfinite(seen[:, 0, 0, 3])
    head = relative_vector_error(me_true[ok], other_true[0][ok], me_shown[ok],
                                 seen[ok, 0, :3, 3])
    hands = np.concatenate([relative_vector_error(me_true[ok], other_true[b][ok],
                                                  me_shown[ok], seen[ok, b, :3, 3])
                            for b in (1, 2)])
    rendered = Trajectory(stamps[ok], seen[ok, 0], "world", "remote_head")
    try:
        delay = 1000 * delay_by_regression(Trajectory(stamps[ok], shown[ok], "world", "head"),
                                           rendered)
    except ColocError:
        delay = float("nan")
    return head, hands, jitter(rendered, spec.jitter_cutoff_hz), delay


def multi_user_metrics(sc: Scenario, sessions: list[SessionResult], cfg: ExperimentConfig,
                       links: dict[tuple[int, int], tuple[Link, ClockMap]]
                       ) -> dict[str, Metrics]:
    """Per receiving user, over the frames both users are aligned: the errors of the vectors
    from the user's eye to the other's head and hands, as seen (the other rendered from the
    shared packets by each method of ``sharing``), the rendered head's jitter and delay, and
    the fist-bump hand error. The configured method's figures carry the plain names, every
    compared method's ``<name>@<method>``. ``links``: from :func:`receive_links`."""
    stamps = sc.stamps
    spec = cfg.sharing
    methods = list(dict.fromkeys([spec.method, *spec.compare]))
    bump_idx = np.clip(np.searchsorted(stamps, sc.fistbump_stamps), 0, len(stamps) - 1)
    bodies = [[u.headset.track_T_eye.poses, u.headset.track_T_lhand.poses,
               u.headset.track_T_rhand.poses] for u in sc.users]
    sent = [_sent(s, b, stamps) for s, b in zip(sessions, bodies, strict=True)]
    out: dict[str, Metrics] = {}
    for i, me in enumerate(sc.users):
        me_true = me.truth.world_T_eye.positions
        me_shown = sessions[i].displayed.poses[:, :3, 3]
        found: dict[str, list] = {m: [[], [], [], []] for m in methods}
        bump_err = []
        for j, other in enumerate(sc.users):
            if i == j:
                continue
            link, clock = links[(i, j)]
            log = _remote_log(link, sent[j])
            frame_s = link.receiver.read(stamps)  # when the receiver renders, on its clock
            truth = [other.truth.world_T_eye.positions, other.truth.world_T_lhand.positions,
                     other.truth.world_T_rhand.positions]
            both = sessions[i].active & sessions[j].active
            for m in methods:
                seen = render(log, clock, frame_s, m, spec)
                for acc, value in zip(found[m], _remote_metrics(
                        seen, sessions[j].displayed.poses, me_true, me_shown, truth, stamps,
                        both, cfg.metrics), strict=True):
                    acc.append(value)
                if m == spec.method:
                    k = bump_idx[both[bump_idx] & np.isfinite(seen[bump_idx, 2, 0, 3])]
                    bump_err.append(relative_vector_error(
                        me.truth.world_T_rhand.positions[k],
                        other.truth.world_T_rhand.positions[k], sent[i][0][k, 2, :3, 3],
                        seen[k, 2, :3, 3]))
        metrics: Metrics = {}
        for m in methods:
            heads, hands, jitters, delays = found[m]
            figures = {"remote_head_error": (rms(np.concatenate(heads)), "m"),
                       "remote_hand_error": (rms(np.concatenate(hands)), "m"),
                       "remote_jitter": (float(np.mean(jitters)), "m"),
                       "remote_delay": (float(np.mean(delays)), "ms")}
            if m == spec.method:
                metrics.update(figures)
            metrics.update({f"{k}@{m}": v for k, v in figures.items()})
        hands = np.concatenate(bump_err)
        metrics["fistbump_hand_error"] = (float(np.mean(hands)) if len(hands)
                                          else float("nan"), "m")
        out[me.name] = metrics
    return out
