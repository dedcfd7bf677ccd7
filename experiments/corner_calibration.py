"""``eye_T_camera`` from the camera's poses (``graph``) against from its corners
(``graph_corners``), with the markers measured and placed by hand.

    python experiments/corner_calibration.py [--seeds 0 1 2 3 4 5]
        [--placements 0 0.01 0.03 0.10] [--seconds 60] [--workers 2] [--keyframe-s 0.05]

Per seed and placement error ``p`` (the markers but the anchors shifted in the wall's plane
by ``p`` metres and turned by ``100 p`` degrees, sigma per axis: 0.01 is 1 cm and 1 degree,
as in configs/sweeps/mapping.yaml; 2 mm off the wall; 0: the markers as measured, nothing
mapped), one user's calibration recording as configs/aruco.yaml's runs simulate them
(its walk, headset, camera and room layout, fast mode; seed, run 1). With markers placed by
hand they are mapped first (``coloc_fg.aruco.mapping``, a 5 mm wall prior) and the poses
solved again on the map; then the
``graph`` calibrates on the poses and ``graph_corners`` on the corners, mapping the markers
along. Prints, per placement, the mean and worst error of each one's ``eye_T_camera`` (and,
mapped, of the markers' positions two-step and joint) over the seeds; how honest each one's
covariance of it is, the mean over the seeds of the normalised estimation error squared of
its translation and of its rotation (each 3 if the covariance is honest); and the seconds
each calibration took (on a worker: the other workers share the machine). ``--keyframe-s``:
the length of ``graph_corners``' alignment keyframes (by default its own). Each recording is a
task of a local Dask cluster (``--workers`` processes of one thread).
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from coloc_fg import geometry as geo
from coloc_fg.aruco.corner_calibration import KEYFRAME_S, CornerRecording, calibrate_on_corners
from coloc_fg.aruco.mapping import MappingParams, map_markers
from coloc_fg.aruco.stream import relocated
from coloc_fg.calibration import calibrate
from coloc_fg.config import load_config
from coloc_fg.experiment.calibrations import normalised_errors
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.scenario import CALIBRATION, placed_layout

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "aruco.yaml"


def _marker_errors_m(layout, truth, rows) -> np.ndarray:
    miss = geo.inverse(layout.world_T_marker[rows]) @ truth.world_T_marker[rows]
    return np.linalg.norm(miss[:, :3, 3], axis=1)


def one(seed: int, placement: float, seconds: float, keyframe_s: float = KEYFRAME_S
        ) -> dict[str, np.ndarray | float]:
    """The errors of one recording: eye_T_camera [m, deg] by each method and their NEES,
    markers [m]."""
    mapping = placement > 0
    cfg = load_config(CONFIG, [f"aruco.layout.placement_error_m={placement}",
                               f"aruco.layout.placement_error_deg={100 * placement}",
                               f"aruco.layout.wall_error_m={0.002 if mapping else 0.0}"])
    model = cfg.aruco
    rec = simulate(CALIBRATION, SimConfig(rate_hz=cfg.rate_hz, duration_s=seconds,
                                          walk=cfg.walk, headset=cfg.headset, mocap=cfg.mocap,
                                          reference=cfg.reference, aruco=model),
                   seed=seed, run=1).users[0]
    camera, planned = model.camera(), model.layout.build()
    params = MappingParams(wall_sigma_m=0.005)
    stream, start_layout, two_step = rec.reference, planned, None
    if mapping:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            two_step = map_markers([(rec.reference.detections, camera)], planned, params)
        start_layout = two_step.layout
        stream = relocated(rec.reference, start_layout, camera, model.pose_limits)
    t0 = time.perf_counter()
    graph = calibrate(rec.headset.track_T_eye, stream.trajectory("capture"), "graph",
                      tracked=rec.headset.tracked, noise="data")
    t1 = time.perf_counter()
    out = calibrate_on_corners([CornerRecording(rec.headset.track_T_eye, stream, camera, graph)],
                               planned, params, map_markers=mapping, start_layout=start_layout,
                               keyframe_s=keyframe_s)
    t2 = time.perf_counter()
    truth = rec.truth.body_T_eye
    res = out.results[0]
    figures: dict[str, np.ndarray | float] = {
        "graph_m": graph.errors(truth)[0], "graph_deg": graph.errors(truth)[1],
        "corners_m": res.errors(truth)[0], "corners_deg": res.errors(truth)[1],
        "corners_sigma_m": float(np.sqrt(np.trace(res.body_T_eye_cov[3:, 3:]))),
        "graph_s": t1 - t0, "corners_s": t2 - t1}
    for name, got in (("graph", graph), ("corners", res)):
        _, figures[f"{name}_nees_t"], figures[f"{name}_nees_r"] = normalised_errors(got, truth)
    if mapping:
        placed = placed_layout(model, seed)
        rows = np.flatnonzero(two_step.mapped & out.markers.mapped)
        figures["two_step_markers_m"] = _marker_errors_m(two_step.layout, placed, rows)
        figures["joint_markers_m"] = _marker_errors_m(out.markers.layout, placed, rows)
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(6)))
    parser.add_argument("--placements", type=float, nargs="+", default=[0.0, 0.01, 0.03, 0.10])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--keyframe-s", type=float, default=KEYFRAME_S)
    args = parser.parse_args()
    if args.workers < 1 or args.seconds < 10 or not args.seeds \
            or any(not 0 <= p <= 0.3 for p in args.placements) \
            or not 0.01 <= args.keyframe_s <= 5.0:
        parser.error("--workers takes 1 or more, --seconds 10 or more, --placements 0-0.3 [m], "
                     "--keyframe-s 0.01-5 [s]")
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        jobs = {(p, s): client.submit(one, s, p, args.seconds, args.keyframe_s, pure=False)
                for p in args.placements for s in args.seeds}
        results = {key: job.result() for key, job in jobs.items()}
    print(f"eye_T_camera of {args.seconds:g} s calibration recordings, seeds "
          f"{' '.join(map(str, args.seeds))} (graph_corners' keyframes {args.keyframe_s:g} s): "
          "mean / worst over the seeds")
    for p in args.placements:
        got = [results[(p, s)] for s in args.seeds]

        def stat(key, scale=1000.0, got=got):
            v = scale * np.concatenate([np.atleast_1d(g[key]) for g in got])
            digits = 2 if scale > 1 else 3
            return f"{v.mean():.{digits}f} / {v.max():.{digits}f}"

        def mean(key, got=got):
            return f"{np.mean([g[key] for g in got]):.2f}"

        where = f"placed {100 * p:g} cm, {100 * p:g} deg off" if p else "measured"
        print(f"markers {where}:")
        print(f"  graph (poses)          {stat('graph_m')} mm, {stat('graph_deg', 1.0)} deg")
        print(f"  graph_corners          {stat('corners_m')} mm, {stat('corners_deg', 1.0)} deg"
              f" (its sigma {stat('corners_sigma_m')} mm)")
        print(f"  NEES (3 if honest), translation / rotation: graph "
              f"{mean('graph_nees_t')} / {mean('graph_nees_r')}, graph_corners "
              f"{mean('corners_nees_t')} / {mean('corners_nees_r')}")
        if p:
            print(f"  markers, two-step map  {stat('two_step_markers_m')} mm")
            print(f"  markers, graph_corners {stat('joint_markers_m')} mm")
        print(f"  seconds a recording: graph {stat('graph_s', 1.0)}, graph_corners "
              f"{stat('corners_s', 1.0)}")


if __name__ == "__main__":
    main()
