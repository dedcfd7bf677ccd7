"""Fit the fast mode's detection model to the rendered mode, and show how well it matches.

Renders one 0.2 m marker (DICT_4X4_100, 1280x960, f = 800 px) from 0.5 to 8 m, 0 to 80
degrees off its normal and with 0 to 10 px of motion blur, runs OpenCV's detector on every
image, fits :class:`~coloc_fg.sim.detection_model.DetectionModel` to what it found and
prints the fitted constants (the defaults in the code are these), then the rendered and the
fast mode side by side on the grid the test checks (0.5-4 m, 0-70 degrees, no blur).

    python experiments/fit_detection_model.py [--per-cell 12] [--seed 0]
"""

from __future__ import annotations

import argparse
import time

from coloc_fg.aruco.camera import Camera
from coloc_fg.sim.detection_fit import (
    agreement,
    concatenate,
    describe,
    fit_detection_model,
    single_marker_views,
)

FIT_DISTANCES = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
FIT_ANGLES = (0, 10, 20, 30, 40, 50, 60, 70, 80)
FIT_BLUR = (0.0, 3.0, 6.0, 10.0, 14.0)  #: the still views, then these blurs (a third as many)
TEST_DISTANCES = (0.5, 1.0, 2.0, 3.0, 4.0)
TEST_ANGLES = (0, 20, 40, 55, 70)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-cell", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    camera = Camera.pinhole()
    t = time.perf_counter()
    still = single_marker_views(camera, FIT_DISTANCES, FIT_ANGLES, args.per_cell,
                                seed=args.seed)
    blurred = single_marker_views(camera, FIT_DISTANCES, FIT_ANGLES, args.per_cell // 3,
                                  blur_px=FIT_BLUR[1:], seed=args.seed + 100)
    views = concatenate(still, blurred)
    print(f"rendered {len(views.detected)} views in {time.perf_counter() - t:.1f} s")
    model = fit_detection_model(views)
    print(describe(model))
    per = 60
    rendered = single_marker_views(camera, TEST_DISTANCES, TEST_ANGLES, per, seed=args.seed + 1)
    fast = single_marker_views(camera, TEST_DISTANCES, TEST_ANGLES, per, mode="fast",
                               model=model, seed=args.seed + 2)
    pairs, flips_r, flips_f = agreement(rendered, fast, TEST_DISTANCES, TEST_ANGLES)
    print(f"\n{'':>14}   detected        corner RMS px     wrong corners     flips")
    print(f"{'distance angle':>14}   rendered  fast  rendered  fast    rendered  fast    "
          "rendered  fast")
    for r, f in pairs:
        print(f"{r.distance_m:8.1f} {r.angle_deg:5.0f}   {r.detection_rate:8.2f} "
              f"{f.detection_rate:5.2f}  {r.corner_rms_px:8.3f} {f.corner_rms_px:5.3f}   "
              f"{r.wrong_rate:8.2f} {f.wrong_rate:5.2f}   {r.flip_rate:8.2f} {f.flip_rate:5.2f}")
    worst_rms = max(abs(f.corner_rms_px / r.corner_rms_px - 1) for r, f in pairs)
    worst_det = max(abs(f.detection_rate - r.detection_rate) for r, f in pairs)
    print(f"worst cell: corner RMS off by {100 * worst_rms:.0f} %, detection rate by "
          f"{100 * worst_det:.0f} points; flips over the grid: rendered {flips_r:.3f}, fast "
          f"{flips_f:.3f}")


if __name__ == "__main__":
    main()
