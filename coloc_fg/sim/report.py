"""The table ``coloc-fg simulate`` prints: what each simulated user's inputs look like.

Per scenario and user: duration and path length; the headset's own tracking error after a
single position+yaw fit over the whole run (its drift, the best any one-time alignment can
do) and without any alignment beyond the first pose (``origin``); relocalisation jumps; the
mocap body's noise against the truth, the latency estimated by cross-correlation (the paper's
measurement) against the one simulated, and the fraction of mocap samples lost.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .. import geometry as geo
from ..latency import estimate_latency
from ..metrics import ate
from .scenario import SCENARIOS, SimConfig, simulate


def simulate_protocol_report(
    seed: int = 0,
    rate_hz: float = 100.0,
    repetitions: int = 10,
    n_users: int = 2,
    scenarios: Sequence[str] | None = None,
) -> list[dict[str, float | int | str]]:
    """Simulate each scenario once and return one row per user."""
    cfg = SimConfig(rate_hz=rate_hz, repetitions=repetitions, n_users=n_users)
    rows = []
    for name in scenarios or SCENARIOS:
        sc = simulate(name, cfg, seed=seed)
        for user in sc.users:
            truth = user.truth.world_T_eye
            tracked = user.headset.tracked
            slam = user.headset.track_T_eye[tracked]
            body_truth = truth.interpolate(cfg.mocap.clock.to_headset(
                user.reference.trajectory().stamps))
            body_meas = user.reference.trajectory().compose(user.truth.body_T_eye, child="eye")
            mocap_err = np.linalg.norm(body_meas.positions - body_truth.positions, axis=1)
            lat = estimate_latency(user.headset.track_T_eye, user.reference.trajectory("arrival"))
            rows.append({
                "scenario": name,
                "user": user.name,
                "duration_s": round(truth.duration, 2),
                "path_m": round(truth.path_length(), 2),
                "slam_ate_posyaw_m": ate(truth, slam, "posyaw").rmse_m,
                "slam_ate_origin_m": ate(truth, slam, "origin").rmse_m,
                "slam_final_yaw_drift_deg": float(np.degrees(
                    user.headset.yaw_drift_rad[-1])),
                "relocalisations": int(len(user.headset.recovery_stamps)),
                "mocap_median_error_m": float(np.median(mocap_err)),
                "mocap_outliers": int(user.reference.outlier.sum()),
                "mocap_lost_fraction": float(1.0 - user.reference.valid.mean()),
                "latency_true_ms": float(1000 * np.mean(
                    user.reference.arrival_stamps
                    - cfg.mocap.clock.to_headset(user.reference.capture_stamps))),
                "latency_estimate_ms": lat.latency_ms,
                "latency_frames": lat.lag_frames,
                "fistbumps": int(len(sc.fistbump_stamps)),
                "rotation_deg_total": float(np.degrees(np.sum(np.abs(np.diff(
                    np.unwrap(geo.yaw_of(truth.poses))))))),
            })
    return rows


COLUMNS = [
    ("scenario", "scenario", "{}"),
    ("user", "user", "{}"),
    ("duration_s", "dur [s]", "{:.0f}"),
    ("path_m", "path [m]", "{:.0f}"),
    ("slam_ate_origin_m", "SLAM ATE origin [cm]", "{:.1f}", 100),
    ("slam_ate_posyaw_m", "SLAM ATE pos+yaw [cm]", "{:.1f}", 100),
    ("slam_final_yaw_drift_deg", "yaw drift [deg]", "{:+.2f}"),
    ("relocalisations", "jumps", "{}"),
    ("mocap_median_error_m", "mocap err [mm]", "{:.2f}", 1000),
    ("mocap_lost_fraction", "lost [%]", "{:.1f}", 100),
    ("latency_true_ms", "latency [ms]", "{:.1f}"),
    ("latency_estimate_ms", "estimated [ms]", "{:.1f}"),
    ("latency_frames", "frames", "{}"),
]


def print_table(rows: list[dict[str, float | int | str]]) -> None:
    """Print rows as an aligned plain-text table."""
    head = [c[1] for c in COLUMNS]
    body = []
    for row in rows:
        cells = []
        for col in COLUMNS:
            key, _, fmt = col[:3]
            scale = col[3] if len(col) > 3 else 1
            value = row[key]
            cells.append(fmt.format(value * scale if scale != 1 else value))
        body.append(cells)
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(head)]
    print("  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
    for r in body:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
