"""Fit the fast mode's detection model to the rendered mode, and show how well it matches.

Renders one 0.2 m marker (DICT_4X4_100, 1280x960, f = 800 px) from 0.5 to 8 m, 0 to 80
degrees off its normal and with 0 to 10 px of motion blur, runs OpenCV's detector on every
image, fits :class:`~coloc_fg.sim.detection_model.DetectionModel` to what it found and
prints the fitted constants (the defaults in the code are these), then the rendered and the
fast mode side by side on the grid the test checks (0.5-4 m, 0-70 degrees, no blur).

    python experiments/fit_detection_model.py [--per-cell 30] [--compare-per-cell 200]
        [--seed 0] [--no-fit] [--noise-floor] [--save-rendered CELLS.csv]

The comparison renders with seed ``seed + 1`` and models with ``seed + 2``; ``--no-fit``
compares the code's default model instead of fitting one, and ``--noise-floor`` also
renders a second sample (seed ``seed + 3``) and compares the two rendered samples, which
shows how far apart two samples of the same detector are; ``--save-rendered`` writes the
rendered sample's figures per cell (``tests/sim/test_detection_fit.py`` holds the fast mode
to the goals against those of ``--no-fit --save-rendered``). The comparison needs many views
a cell: a view's corner errors share most of their error (the marker's roll and place in
the image alias its edges), so two rendered samples of 60 views a cell differ by far more
than two of 200.
"""

from __future__ import annotations

import argparse
import sys
import time

from coloc_fg.aruco.camera import Camera
from coloc_fg.sim.detection_fit import (
    Views,
    agreement,
    cell_stats,
    concatenate,
    describe,
    fit_detection_model,
    save_cell_stats,
    single_marker_views,
)
from coloc_fg.sim.detection_model import DetectionModel

FIT_DISTANCES = (0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
FIT_ANGLES = (0, 10, 20, 30, 40, 50, 60, 70, 80)
FIT_BLUR = (0.0, 3.0, 6.0, 10.0, 14.0)  #: the still views, then these blurs (a third as many)
TEST_DISTANCES = (0.5, 1.0, 2.0, 3.0, 4.0)
TEST_ANGLES = (0, 20, 40, 55, 70)


def fitted_model(camera: Camera, per_cell: int, seed: int) -> DetectionModel:
    """The model fitted to rendered views of the fit's grid."""
    t = time.perf_counter()
    still = single_marker_views(camera, FIT_DISTANCES, FIT_ANGLES, per_cell, seed=seed)
    blurred = single_marker_views(camera, FIT_DISTANCES, FIT_ANGLES, per_cell // 3,
                                  blur_px=FIT_BLUR[1:], seed=seed + 100)
    views = concatenate(still, blurred)
    print(f"rendered {len(views.detected)} views in {time.perf_counter() - t:.1f} s")
    model = fit_detection_model(views)
    print(describe(model))
    return model


def compare(a: Views, b: Views, names: tuple[str, str]) -> None:
    """The two samples side by side on the test's grid, and their worst cell."""
    pairs, flips_a, flips_b = agreement(a, b, TEST_DISTANCES, TEST_ANGLES)
    first, second = (f"{n[:8]:>8}" for n in names)
    print(f"\n{'':>14}   detected          corner RMS px       wrong corners       flips")
    print(f"{'distance angle':>14}   {first} {second}   {first} {second}   {first} "
          f"{second}   {first} {second}")
    for r, f in pairs:
        print(f"{r.distance_m:8.1f} {r.angle_deg:5.0f}   {r.detection_rate:8.2f} "
              f"{f.detection_rate:8.2f}   {r.corner_rms_px:8.3f} {f.corner_rms_px:8.3f}   "
              f"{r.wrong_rate:8.2f} {f.wrong_rate:8.2f}   {r.flip_rate:8.2f} {f.flip_rate:8.2f}")
    worst = max(pairs, key=lambda p: abs(p[1].corner_rms_px / p[0].corner_rms_px - 1))
    off = worst[1].corner_rms_px / worst[0].corner_rms_px - 1
    worst_det = max(abs(f.detection_rate - r.detection_rate) for r, f in pairs)
    print(f"worst cell: corner RMS off by {100 * abs(off):.0f} % ({worst[0].distance_m:.1f} m, "
          f"{worst[0].angle_deg:.0f} deg), detection rate by {100 * worst_det:.0f} points; "
          f"flips over the grid: {names[0]} {flips_a:.3f}, {names[1]} {flips_b:.3f} "
          f"({f'{flips_b / flips_a:.2f}x' if flips_a > 0 else f'none in {names[0]}'})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-cell", type=int, default=30, help="views a cell of the fit")
    ap.add_argument("--compare-per-cell", type=int, default=200,
                    help="views a cell of the comparison")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-fit", action="store_true",
                    help="compare the code's default model, fit none")
    ap.add_argument("--noise-floor", action="store_true",
                    help="also compare two rendered samples")
    ap.add_argument("--save-rendered", metavar="CELLS.csv",
                    help="write the rendered sample's figures per cell")
    args = ap.parse_args()
    if args.per_cell < 3 or args.compare_per_cell < 1:
        ap.error("--per-cell takes 3 views or more (a third of them blurred), "
                 "--compare-per-cell 1 or more")
    camera = Camera.pinhole()
    model = DetectionModel() if args.no_fit else fitted_model(camera, args.per_cell,
                                                              args.seed)
    per = args.compare_per_cell
    rendered = single_marker_views(camera, TEST_DISTANCES, TEST_ANGLES, per, seed=args.seed + 1)
    fast = single_marker_views(camera, TEST_DISTANCES, TEST_ANGLES, per, mode="fast",
                               model=model, seed=args.seed + 2)
    compare(rendered, fast, ("rendered", "fast"))
    if args.save_rendered:
        save_cell_stats(args.save_rendered, cell_stats(rendered, TEST_DISTANCES, TEST_ANGLES),
                        f"rendered views, {per} a cell, seed {args.seed + 1}: python "
                        f"experiments/fit_detection_model.py {' '.join(sys.argv[1:])}")
    if args.noise_floor:
        again = single_marker_views(camera, TEST_DISTANCES, TEST_ANGLES, per,
                                    seed=args.seed + 3)
        compare(rendered, again, ("rendered", "again"))


if __name__ == "__main__":
    main()
