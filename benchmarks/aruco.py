"""What markers cost: rendered frames per second per core at 1280x960 with OpenCV's detector
(goal: at least 50), the fast mode's speed-up over it (goal: at least 100x), and a run of
configs/aruco.yaml in the fast mode against the same run on mocap (goal: at most 2x); with
each mode, how far its poses are off the truth (median and worst); the detection stage alone
in each mode (rendering and OpenCV's detector, or the model of it) against the rest of a
frame, the same in both (the motion and the headset, each image's PnP and its covariance,
the stream: the fast mode's seconds a frame less its detection's; the stage is each mode's
best of three timings on the run's first 600 images); and what each strategy adds to the run
on markers (the run with that strategy alone, the same simulation).

    python benchmarks/aruco.py [--json] [--scenario patrol] [--seconds 60] [--config FILE]
                               [--repeat 3]

``--config configs/aruco_room_cameras.yaml`` measures the outside-in setup: a frame is then
one image of each room camera. One thread (OpenCV's too) measures frames per core. The run
ratio uses one scenario of the config, seed 0, no calibration comparison or figures, on one
process, so the two runs differ by the reference only; the two are timed ``--repeat`` times
alternately and the best of each kept (the first of them also pays for what a process does
once, and the machine's noise only adds). The detection stage is timed on the
headset camera's images of the rendered run (``configs/aruco.yaml``'s setup; with room
cameras it is not measured apart). Timings on these shared machines are
noisy: compare figures from one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

from coloc_fg import geometry as geo
from coloc_fg.config import load_config
from coloc_fg.experiment import run_experiment
from coloc_fg.experiment.cell import sim_config
from coloc_fg.sim import simulate
from coloc_fg.sim.detection_model import image_motion
from coloc_fg.sim.detector import SimDetector

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "aruco.yaml"


def _time(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _pose_errors_mm(user) -> np.ndarray:
    """How far each pose of the user's reference is from the truth [mm]."""
    ref = user.reference
    m = ref.measured
    truth = user.truth.world_T_eye.interpolate(ref.capture_stamps[m]).poses \
        @ geo.inverse(user.truth.body_T_eye)
    return 1000 * np.linalg.norm(ref.world_T_body[m][:, :3, 3] - truth[:, :3, 3], axis=1)


def _detection_stage_s(aruco, user, images: int = 600, repeats: int = 3) -> dict[str, float]:
    """Seconds per image of each mode's detector alone on the user's first ``images`` headset
    camera images (the true camera poses at the reference's captures, blurred over the
    exposure): the best of ``repeats`` timings of each mode (the machine's noise only adds)."""
    camera, layout = aruco.camera(), aruco.layout.build()
    eye_T_camera = geo.inverse(user.truth.body_T_eye)
    truth = user.truth.world_T_eye
    capture = user.reference.capture_stamps[:images]
    half = aruco.exposure_ms / 2000.0
    camera_T_world = [geo.inverse(truth.interpolate(np.clip(t, truth.stamps[0], truth.stamps[-1]))
                                  .poses @ eye_T_camera)
                      for t in (capture, capture - half, capture + half)]
    motion = image_motion(camera, layout, camera_T_world[1], camera_T_world[2])

    def detect(detector: SimDetector) -> None:
        # the rendered mode's images on their own generators, spawned as the simulation
        # does (timed: a part of its stage); the fast mode takes none
        rng = np.random.default_rng(0)
        detector.detect_frames(camera_T_world[0], motion, rng, rng.spawn(len(capture))
                               if detector.mode == "rendered" else None)

    seconds = {}
    for mode in ("rendered", "fast"):
        detector = SimDetector(mode, camera, layout, aruco.detection, aruco.pixel_noise)
        seconds[mode] = min(_time(lambda d=detector: detect(d))
                            for _ in range(repeats)) / len(capture)
    return seconds


def main() -> None:
    import cv2

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--scenario", default="patrol")
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated seconds")
    parser.add_argument("--config", type=Path, default=CONFIG, help="an ArUco config")
    parser.add_argument("--repeat", type=int, default=3,
                        help="timings of each run for the ratio (the best kept)")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    base = ["seeds=[0]", "figures=false", "calibration.compare=[]", "sharing.compare=[]",
            f"scenarios=[{{name: {args.scenario}, duration_s: {args.seconds}}}]"]
    figures = {}
    for mode in ("rendered", "fast"):
        cfg = load_config(args.config, [*base, f"aruco.mode={mode}"])
        spec = cfg.scenarios[0]
        sc = None

        def make(cfg=cfg, spec=spec):
            nonlocal sc
            sc = simulate(spec.motion, sim_config(cfg, spec), seed=0)

        seconds = _time(make)
        ref = sc.users[0].reference
        err = _pose_errors_mm(sc.users[0])
        if mode == "rendered" and cfg.aruco.setup == "headset_camera":
            stage = _detection_stage_s(cfg.aruco, sc.users[0])
        figures[mode] = {"frames": len(ref), "seconds": seconds,
                         "frames_per_s": len(ref) / seconds,
                         "posed": float(np.mean(ref.measured)),
                         "error_median_mm": float(np.median(err)),
                         "error_max_mm": float(err.max())}
    speedup = figures["fast"]["frames_per_s"] / figures["rendered"]["frames_per_s"]
    if cfg.aruco.setup == "headset_camera":
        shared_s = figures["fast"]["seconds"] / figures["fast"]["frames"] - stage["fast"]
        detection = {"detection_rendered_ms": 1000 * stage["rendered"],
                     "detection_fast_ms": 1000 * stage["fast"],
                     "detection_speedup": stage["rendered"] / stage["fast"],
                     "rest_of_frame_ms": 1000 * shared_s}
    else:
        detection = {}
    cv2.setNumThreads(-1)
    runs = {"mocap": np.inf, "aruco": np.inf}
    for _ in range(args.repeat):  # the two alternately, the best of each kept
        for reference in runs:
            cfg = load_config(args.config, [*base, f"reference={reference}"])
            runs[reference] = min(runs[reference], _time(lambda cfg=cfg: run_experiment(cfg)))
    aruco_cfg = load_config(args.config, [*base, "reference=aruco"])
    alone = {s.column: _time(lambda s=s: run_experiment(dataclasses.replace(
        aruco_cfg, strategies=[s]))) for s in aruco_cfg.strategies}
    out = {"rendered_frames_per_s_per_core": figures["rendered"]["frames_per_s"],
           "fast_frames_per_s_per_core": figures["fast"]["frames_per_s"],
           "fast_speedup": speedup, "run_mocap_s": runs["mocap"], "run_aruco_s": runs["aruco"],
           "run_ratio": runs["aruco"] / runs["mocap"],
           **{f"{mode}_error_{k}_mm": figures[mode][f"error_{k}_mm"]
              for mode in figures for k in ("median", "max")},
           **detection, **{f"run_aruco_{column}_alone_s": t for column, t in alone.items()}}
    aruco = load_config(args.config).aruco
    setup = aruco.setup
    images = len(aruco.room.positions(aruco.layout.side_m)) if setup == "room_cameras" else 1
    size = f"{aruco.width}x{aruco.height}"
    print(f"{args.config.name} ({setup}), {args.scenario}, {args.seconds:g} s")
    print(f"rendered: {figures['rendered']['frames']} frames of "
          f"{size if images == 1 else f'{images} images of {size}'} in "
          f"{figures['rendered']['seconds']:.1f} s: {out['rendered_frames_per_s_per_core']:.0f} "
          f"frames/s on one core (goal >= 50), a pose from {figures['rendered']['posed']:.0%}")
    print(f"fast: {out['fast_frames_per_s_per_core']:.0f} frames/s, {speedup:.0f}x the rendered "
          f"mode (goal >= 100x), a pose from {figures['fast']['posed']:.0%}")
    if detection:
        print(f"the detection stage alone: rendered {detection['detection_rendered_ms']:.2f} "
              f"ms per image, fast {detection['detection_fast_ms']:.3f} ms: "
              f"{detection['detection_speedup']:.0f}x; the rest of a frame (motion, headset, "
              f"PnP, stream), the same in both modes: {detection['rest_of_frame_ms']:.2f} ms")
    for mode in figures:
        print(f"{mode}: the poses are off the truth by {figures[mode]['error_median_mm']:.2f} "
              f"mm (median), {figures[mode]['error_max_mm']:.1f} mm at worst")
    print(f"{args.scenario}, {args.seconds:g} s: the run on mocap {runs['mocap']:.1f} s, on "
          f"markers (fast) {runs['aruco']:.1f} s: {out['run_ratio']:.2f}x (goal <= 2x)")
    print("each strategy alone on markers: " + ", ".join(f"{c} {t:.1f} s"
                                                         for c, t in alone.items()))
    if args.json:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
