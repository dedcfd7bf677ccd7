"""What the estimators cost: online per-frame updates, batch solves, and full re-solves.

    python benchmarks/estimator.py [--json] [--minutes 30] [--batch-minutes 10]

- ``online_update_ms_median`` / ``_p99``: one headset frame of the ``gtsam_fixed_lag`` backend
  (the frame, the samples that arrived with it, the estimate) over a 1-minute session, one user;
  ``online_update_ms_median_30min``: the same over the last minute of a ``--minutes`` session
  (flat means the cost does not grow with the session);
- ``online_kf_ms_median``: the same for ``filterpy_kf``;
- ``batch_10min_s``: the ``graph`` calibration (``body_T_eye``, clock offset, drifting chain) on a
  ``--batch-minutes`` single-user session at 100 Hz;
- ``full_resolve_over_fixed_lag``: re-solving the whole history at a mocap sample (what
  VINS-Fusion's global fusion does: LM on the same chain of built-in factors, after 1 minute
  of history; it grows with the history) over one fixed-lag update: the ratio to beat.

The last line with ``--json`` is one JSON object. Timings on these shared machines are noisy:
compare figures from one run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from coloc_fg.backends import make_backend
from coloc_fg.calibration.graph import calibrate_graph
from coloc_fg.sim import SimConfig, simulate


def online_costs(name: str, duration_s: float, last_s: float = 60.0) -> np.ndarray:
    """Per-frame cost [ms] over the last ``last_s`` of a session of ``duration_s``."""
    user = simulate("patrol", SimConfig(duration_s=duration_s), seed=0).users[0]
    backend = make_backend(name)
    backend.reset(user.truth.body_T_eye)
    hs, m = user.headset.track_T_eye, user.reference
    meas = np.flatnonzero(m.measured)
    counts = np.searchsorted(m.arrival_stamps[meas], hs.stamps, side="right")
    costs = []
    prev = 0
    t_last = hs.stamps[-1] - last_s
    for k, cnt in enumerate(counts):
        t0 = time.perf_counter()
        backend.add_frame(float(hs.stamps[k]), hs.poses[k])
        for j in meas[prev:cnt]:
            backend.add_observation(float(m.capture_stamps[j]), m.world_T_body[j])
        backend.estimate()
        dt = time.perf_counter() - t0
        prev = cnt
        if hs.stamps[k] >= t_last:
            costs.append(1000 * dt)
    return np.array(costs)


def full_resolve_seconds(history_s: float = 60.0, keyframe_s: float = 0.1,
                         rate_hz: float = 100.0) -> float:
    """One batch LM solve of the whole history: the fixed-lag smoother's chain (a keyframe per
    ``keyframe_s``, a prior per mocap sample, gtsam's built-in factors) over ``history_s``."""
    import gtsam

    rng = np.random.default_rng(0)
    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    between = gtsam.noiseModel.Diagonal.Sigmas(np.full(6, 0.001))
    prior = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(1.345),
                                           gtsam.noiseModel.Diagonal.Sigmas(np.full(6, 0.002)))
    n = int(history_s / keyframe_s)
    for k in range(n):
        values.insert(k, gtsam.Pose3())
        if k:
            graph.add(gtsam.BetweenFactorPose3(k - 1, k, gtsam.Pose3(), between))
        for _ in range(int(keyframe_s * rate_hz)):
            graph.add(gtsam.PriorFactorPose3(k, gtsam.Pose3.Expmap(rng.normal(0, 0.002, 6)),
                                             prior))
    t0 = time.perf_counter()
    gtsam.LevenbergMarquardtOptimizer(graph, values).optimize()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--batch-minutes", type=float, default=10.0)
    args = parser.parse_args()
    short = online_costs("gtsam_fixed_lag", 60.0)
    long = online_costs("gtsam_fixed_lag", 60.0 * args.minutes)
    kf = online_costs("filterpy_kf", 60.0)
    user = simulate("patrol", SimConfig(duration_s=60.0 * args.batch_minutes), seed=2).users[0]
    t0 = time.perf_counter()
    res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory())
    batch_s = time.perf_counter() - t0
    t_err = float(np.linalg.norm((np.linalg.inv(user.truth.body_T_eye) @ res.body_T_eye)[:3, 3]))
    out = {
        "online_update_ms_median": round(float(np.median(short)), 4),
        "online_update_ms_p99": round(float(np.percentile(short, 99)), 4),
        f"online_update_ms_median_{args.minutes:g}min": round(float(np.median(long)), 4),
        "online_update_ms_median_30min": round(float(np.median(long)), 4),
        "online_kf_ms_median": round(float(np.median(kf)), 4),
        f"batch_{args.batch_minutes:g}min_s": round(batch_s, 2),
        "batch_10min_s": round(batch_s, 2),
        "batch_calibration_error_mm": round(1000 * t_err, 3),
        "full_resolve_1min_s": round(full_resolve_seconds(60.0), 4),
        "full_resolve_over_fixed_lag": round(
            1000 * full_resolve_seconds(60.0) / float(np.median(short)), 1),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:>36}: {value}")


if __name__ == "__main__":
    main()
