"""What markers cost: rendered frames per second per core at 1280x960 with OpenCV's detector
(goal: at least 50), the fast mode's speed-up over it (goal: at least 100x), and a run of
configs/aruco.yaml in the fast mode against the same run on mocap (goal: at most 2x).

    python benchmarks/aruco.py [--json] [--scenario patrol] [--seconds 60]

One thread (OpenCV's too) measures frames per core. The run ratio uses one scenario of the
config, seed 0, no calibration comparison or figures, on one process, so the two runs
differ by the reference only. Timings on these shared machines are noisy: compare figures
from one run.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from coloc_fg.config import load_config
from coloc_fg.experiment import run_experiment
from coloc_fg.experiment.cell import sim_config
from coloc_fg.sim import simulate

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "aruco.yaml"


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    import cv2

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--scenario", default="patrol")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    base = ["seeds=[0]", "figures=false", "calibration.compare=[]", "sharing.compare=[]",
            f"scenarios=[{{name: {args.scenario}, duration_s: {args.seconds}}}]"]
    figures = {}
    for mode in ("rendered", "fast"):
        cfg = load_config(CONFIG, [*base, f"aruco.mode={mode}"])
        spec = cfg.scenarios[0]
        sc = None

        def make(cfg=cfg, spec=spec):
            nonlocal sc
            sc = simulate(spec.motion, sim_config(cfg, spec), seed=0)

        seconds = _time(make)
        ref = sc.users[0].reference
        figures[mode] = {"frames": len(ref), "seconds": seconds,
                         "frames_per_s": len(ref) / seconds,
                         "posed": float(np.mean(ref.measured))}
    speedup = figures["fast"]["frames_per_s"] / figures["rendered"]["frames_per_s"]
    cv2.setNumThreads(-1)
    runs = {}
    for reference in ("mocap", "aruco"):
        cfg = load_config(CONFIG, [*base, f"reference={reference}"])
        runs[reference] = _time(lambda cfg=cfg: run_experiment(cfg))
    out = {"rendered_frames_per_s_per_core": figures["rendered"]["frames_per_s"],
           "fast_frames_per_s_per_core": figures["fast"]["frames_per_s"],
           "fast_speedup": speedup, "run_mocap_s": runs["mocap"], "run_aruco_s": runs["aruco"],
           "run_ratio": runs["aruco"] / runs["mocap"]}
    print(f"rendered: {figures['rendered']['frames']} frames of 1280x960 in "
          f"{figures['rendered']['seconds']:.1f} s: {out['rendered_frames_per_s_per_core']:.0f} "
          f"frames/s on one core (goal >= 50), a pose from {figures['rendered']['posed']:.0%}")
    print(f"fast: {out['fast_frames_per_s_per_core']:.0f} frames/s, {speedup:.0f}x the rendered "
          f"mode (goal >= 100x), a pose from {figures['fast']['posed']:.0%}")
    print(f"{args.scenario}, {args.seconds:g} s: the run on mocap {runs['mocap']:.1f} s, on "
          f"markers (fast) {runs['aruco']:.1f} s: {out['run_ratio']:.2f}x (goal <= 2x)")
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
