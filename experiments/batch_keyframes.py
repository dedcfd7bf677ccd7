"""How the batch graph's keyframe length changes its calibration of body_T_eye.

    python experiments/batch_keyframes.py [--seeds 0 1 2 3 4 5] [--keyframes 0.05 0.1 0.3]

Simulates 60 s calibration recordings (default noise, relocalisations at 0.05 per minute as in
configs/paper.yaml; one per seed) and calibrates each with the ``graph`` calibration at every
keyframe length, printing the mean and worst error of ``body_T_eye`` and the mean clock-offset
error.
These six recordings (seeds 0-5) are the ones the default keyframe length was chosen on; the
27 recordings of configs/paper.yaml are held out.
"""

from __future__ import annotations

import argparse

import numpy as np

from coloc_fg.calibration import offset_error
from coloc_fg.calibration.graph import BatchParams, calibrate_graph
from coloc_fg.sim import HeadsetModel, SimConfig, simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(6)))
    parser.add_argument("--keyframes", type=float, nargs="+", default=[0.05, 0.1, 0.3])
    args = parser.parse_args()
    cfg = SimConfig(duration_s=60.0, headset=HeadsetModel(reloc_per_min=0.05))
    users = [simulate("calibration", cfg, seed=s).users[0] for s in args.seeds]
    print(f"{len(users)} recordings of 60 s; body_T_eye error and clock-offset error")
    print(f"{'keyframe [s]':>12}  {'mean [mm]':>9}  {'worst [mm]':>10}  {'rot [deg]':>9}  "
          f"{'offset [ms]':>11}")
    for keyframe_s in args.keyframes:
        params = BatchParams(keyframe_s=keyframe_s)
        t_err, r_err, off = [], [], []
        for user in users:
            res = calibrate_graph(user.headset.track_T_eye, user.reference.trajectory("capture"),
                                  params=params)
            t, r = offset_error(res.body_T_eye, user.truth.body_T_eye)
            t_err.append(t)
            r_err.append(r)
            off.append(abs(res.clock_offset_s - cfg.mocap.clock_offset_s))
        print(f"{keyframe_s:>12g}  {1000 * np.mean(t_err):>9.3f}  {1000 * np.max(t_err):>10.2f}"
              f"  {np.mean(r_err):>9.4f}  {1000 * np.mean(off):>11.3f}")


if __name__ == "__main__":
    main()
