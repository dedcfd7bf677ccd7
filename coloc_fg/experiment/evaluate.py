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
                               other's head, as seen (the other rendered from shared poses)
"""

from __future__ import annotations

import numpy as np

from ..config import ExperimentConfig, MetricsSpec
from ..errors import ColocError
from ..latency import estimate_latency
from ..metrics import ate_paired, correction_steps, jitter, relative_vector_error, rms
from ..session import SessionResult, State
from ..sharing import receive_indices, render_remote
from ..sim import Scenario
from ..trajectory import Trajectory

Metrics = dict[str, tuple[float, str]]  #: metric name -> (value, unit)


def session_metrics(res: SessionResult, world_T_eye: Trajectory, spec: MetricsSpec,
                    name: str = "user") -> Metrics:
    """The single-user metrics of one session against the true eye (same stamps)."""
    act = res.active
    if act.sum() < 10:
        raise ColocError(f"{name}: the session never reached TRACK "
                         f"(events: {[e.target.name for e in res.events]})")
    shown = res.displayed[act]
    truth = world_T_eye[act]
    rec = res.received_world_T_eye[act]
    ok = np.isfinite(rec[:, 0, 3])
    received = Trajectory(shown.stamps[ok], rec[ok], "world", "reference_eye")
    steps = correction_steps(res.world_T_track[act], res.track_T_eye[act],
                             spec.perceptible_translation_m, spec.perceptible_rotation_deg)
    out = {
        "ate_rmse": (ate_paired(truth, shown).rmse_m, "m"),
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
                          ("display_latency", truth, shown)):
        try:
            out[key] = (estimate_latency(ref, dly, signal="velocity").latency_ms, "ms")
        except ColocError:
            out[key] = (float("nan"), "ms")
    return out


def multi_user_metrics(sc: Scenario, sessions: list[SessionResult], cfg: ExperimentConfig,
                       rng: np.random.Generator) -> dict[str, Metrics]:
    """Per receiving user: fist-bump hand error and remote head error, as seen."""
    stamps = sc.stamps
    shown_head = [s.displayed.poses for s in sessions]
    shown_hand = [s.world_T_track.poses @ u.headset.track_T_rhand.poses
                  for s, u in zip(sessions, sc.users, strict=True)]
    out: dict[str, Metrics] = {}
    bump_idx = np.clip(np.searchsorted(stamps, sc.fistbump_stamps), 0, len(stamps) - 1)
    for i, me in enumerate(sc.users):
        head_err, hand_err = [], []
        for j, other in enumerate(sc.users):
            if i == j:
                continue
            idx = receive_indices(stamps, stamps, cfg.network, rng)
            seen_head = render_remote(shown_head[j], idx)
            seen_hand = render_remote(shown_hand[j], idx)
            both = sessions[i].active & sessions[j].active & np.isfinite(seen_head[:, 0, 3])
            head_err.append(relative_vector_error(
                me.truth.world_T_eye.positions[both], other.truth.world_T_eye.positions[both],
                shown_head[i][both, :3, 3], seen_head[both, :3, 3]))
            k = bump_idx[both[bump_idx]]
            hand_err.append(relative_vector_error(
                me.truth.world_T_rhand.positions[k], other.truth.world_T_rhand.positions[k],
                shown_hand[i][k, :3, 3], seen_hand[k, :3, 3]))
        heads, hands = np.concatenate(head_err), np.concatenate(hand_err)
        out[me.name] = {
            "remote_head_error": (rms(heads), "m"),
            "fistbump_hand_error": (float(np.mean(hands)) if len(hands) else float("nan"),
                                    "m"),
        }
    return out
