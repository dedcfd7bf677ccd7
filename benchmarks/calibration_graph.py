"""The calibration graph's sample factors: one gtsam CustomFactor per sample (Python called back
for every sample) against all of a user's samples on numpy stacks
(:mod:`coloc_fg.calibration.sample_factors`), on one 60 s calibration recording's graph (100 Hz
mocap, 0.05 s keyframes): the time of the graph's error, of its linearisation and of one
Gauss-Newton step, and how far the two disagree. Ratios within one run; the machine is shared.

    python benchmarks/calibration_graph.py [--repeat 5]
"""

import argparse
import time

import numpy as np

from coloc_fg.calibration.graph_model import BatchParams, _build
from coloc_fg.calibration.hand_eye import calibrate_pairs
from coloc_fg.calibration.pairing import pair_poses
from coloc_fg.sim import SimConfig, simulate


def _best(f, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    user = simulate("calibration", SimConfig(duration_s=60.0), seed=0).users[0]
    stamps, a, b = pair_poses(user.headset.track_T_eye, user.reference.trajectory(), 0.0)
    x0, _ = calibrate_pairs(a[::10], b[::10], "paper")
    params = BatchParams()
    graph, values, _, _ = _build(a, b, stamps, params, params.drift, x0)
    reference = graph.others.clone()
    t0 = time.perf_counter()
    reference.push_back(graph.samples[0].as_custom_factors())
    build_s = time.perf_counter() - t0
    print(f"{len(a)} samples, {len(graph.samples[0].keys_a)} keyframes "
          f"(making the CustomFactors: {build_s:.3f} s)")
    print(f"{'':24s}{'CustomFactors [s]':>18s}{'numpy [s]':>12s}{'ratio':>8s}")
    for name, call in (("error", lambda g: g.error(values)),
                       ("linearize", lambda g: g.linearize(values)),
                       ("Gauss-Newton step", lambda g: g.linearize(values).optimize())):
        old = _best(lambda call=call: call(reference), args.repeat)
        new = _best(lambda call=call: call(graph), args.repeat)
        print(f"{name:24s}{old:18.4f}{new:12.4f}{old / new:8.1f}x")
    step_old = reference.linearize(values).optimize()
    step_new = graph.linearize(values).optimize()
    keys = [graph.samples[0].key_x, *graph.samples[0].keys_a]
    diff = max(np.abs(step_old.at(int(k)) - step_new.at(int(k))).max() for k in keys)
    scale = max(np.abs(step_old.at(int(k))).max() for k in keys)
    print(f"the error: {reference.error(values):.10g} (CustomFactors), "
          f"{graph.error(values):.10g} (numpy); the step differs by {diff:.1e} "
          f"(its largest component {scale:.1e})")


if __name__ == "__main__":
    main()
