"""``coloc-fg eval`` (trajectory errors, evo's figures, a plot and a rerun recording of them)
and ``coloc-fg calibrate``."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from .. import plots
from ..alignment import AlignMode, apply_alignment
from ..calibration import (
    CalibrationMethod,
    CalibrationResult,
    calibrate,
    load_calibration,
    reestimate_clock,
    save_calibration,
)
from ..calibration.calibrate import NOISE_SOURCES
from ..clock import ClockModel
from ..errors import ColocError
from ..io import read_trajectory
from ..metrics import AteResult, ate_paired
from ..rrd import RecordingWriter, Views
from ..trajectory import Trajectory, associate

ALIGN_LABELS = {"none": "(not aligned)", "se3": "(with SE(3) Umeyama alignment)",
                "sim3": "(with Sim(3) Umeyama alignment)",
                "posyaw": "(with position + yaw alignment)",
                "origin": "(with origin alignment)"}


def _add_eval(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="absolute trajectory error of EST against REF (evo-compatible figures)",
        description="Absolute trajectory error of EST against REF. With the default "
        "association the figures equal evo_ape's.",
    )
    p.add_argument("ref", help="reference trajectory file")
    p.add_argument("est", help="estimated trajectory file")
    p.add_argument("--ref-format", default="tum", help="format of REF (default: tum)")
    p.add_argument("--est-format", default="tum", help="format of EST (default: tum)")
    p.add_argument("--align", default="none", choices=[m.value for m in AlignMode],
                   help="alignment of EST onto REF before the error (default: none)")
    p.add_argument("--t-max-diff", type=float, default=0.01, metavar="S",
                   help="max. time difference [s] for associating stamps (default: 0.01)")
    p.add_argument("--t-offset", type=float, default=0.0, metavar="S",
                   help="time offset [s] added to EST's stamps (default: 0)")
    p.add_argument("--association", default="nearest", choices=("nearest", "interpolate"),
                   help="nearest stamp as evo (default) or interpolation of EST")
    p.add_argument("--calibration", metavar="CAL.yaml",
                   help="REF is a mocap body and EST a headset: compare EST with the eye pose "
                   "the mocap implies (body_T_eye of coloc-fg calibrate; the clock offset and "
                   "its drift re-estimated on these two files with that body_T_eye held); "
                   "with --align none the calibration's room alignment is applied to EST")
    p.add_argument("--keep-clock-offset", action="store_true",
                   help="with --calibration: use the calibration's clock (its offset, and "
                   "its drift from the calibration's epoch) instead of re-estimating it")
    p.add_argument("--normalize-quaternions", action="store_true",
                   help="accept quaternions whose norm is not 1 (within 1e-3) and normalise "
                   "them (default: an error naming the line)")
    p.add_argument("--plot", metavar="FILE.png",
                   help="write the error over time and a top-down view (EST coloured by its "
                   "error, after the alignment), as evo's plots give (.png, .pdf or .svg)")
    p.add_argument("--rerun", metavar="FILE.rrd",
                   help="write both trajectories and the per-pose error as a rerun "
                   "recording (open it with coloc-fg view FILE.rrd)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_eval)


def _output(path: str | None, flag: str, suffixes: tuple[str, ...]) -> Path | None:
    """An output file named by ``flag``, checked before any work."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise ColocError(f"{flag} {path}: expected a file name ending in "
                         f"{' or '.join(suffixes)}")
    if p.is_dir() or not p.parent.is_dir():
        raise ColocError(f"{flag} {path}: not a file in an existing folder")
    return p


def _plot(path: Path, ref: Trajectory, est: Trajectory, res: AteResult, title: str) -> None:
    fig, axes = plots.figure(1, 2, (6.0, 4.6))
    t = res.stamps - res.stamps[0]
    plots.error_over_time(axes[0, 0], t, res.errors_m, "translation error", "C0")
    axes[0, 0].axhline(100 * res.rmse_m, color="C3", ls="--", lw=1.0,
                       label=f"RMSE {100 * res.rmse_m:.2f} cm")
    axes[0, 0].set_xlabel(f"time since {res.stamps[0]:.2f} s [s]")
    axes[0, 0].set_ylim(0.0, 115 * float(res.errors_m.max()) + 1e-6)
    axes[0, 0].ticklabel_format(axis="y", useOffset=False)
    axes[0, 0].legend(loc="upper right")
    axes[0, 0].set_title("APE w.r.t. translation")
    vmax = max(0.2, 100 * float(res.errors_m.max()))
    lines = plots.topdown(axes[0, 1], est.positions[:, :2], ref.positions[:, :2],
                          res.errors_m, vmax, "EST coloured by its error (grey: REF)")
    plots.error_colorbar(fig, lines, axes[0, 1], vmax, "translation error [cm]")
    fig.suptitle(title, fontsize=10)
    plots.save(fig, path)


def _record(path: Path, ref: Trajectory, est: Trajectory, res: AteResult) -> None:
    w = RecordingWriter(path.stem)
    w.poses("world/reference/pose", ref.stamps, ref.poses)
    w.path("world/reference/path", ref.positions, (150, 150, 150))
    w.poses("world/estimate/pose", est.stamps, est.poses)
    w.path("world/estimate/path", est.positions, (31, 119, 180))
    w.scalars("errors/translation", res.stamps, res.errors_m)
    w.scalars("errors/rotation_deg", res.stamps, res.errors_deg)
    path.write_bytes(w.finish(Views("world", "trajectories", [
        ("translation error [m]", ["errors/translation"]),
        ("rotation error [deg]", ["errors/rotation_deg"])])))


def _cmd_eval(args: argparse.Namespace) -> int:
    if args.keep_clock_offset and not args.calibration:
        raise ColocError("--keep-clock-offset needs --calibration")
    plot = _output(args.plot, "--plot", (".png", ".pdf", ".svg"))
    recording = _output(args.rerun, "--rerun", (".rrd",))
    options = {"normalize": True} if args.normalize_quaternions else {}
    ref = read_trajectory(args.ref, args.ref_format, **options)
    est = read_trajectory(args.est, args.est_format, **options)
    clock: ClockModel | None = None
    note = ""
    if args.calibration:
        cal = load_calibration(args.calibration)
        clock, note = (cal.clock, "") if args.keep_clock_offset else _run_clock(cal, est, ref)
        # the eye pose the mocap implies, on the headset's clock
        ref = Trajectory(clock.to_headset(ref.stamps), ref.poses, ref.parent, ref.child)
        ref = ref.compose(cal.body_T_eye, child="eye")
        if args.align == "none":
            est = est.premultiply(cal.world_T_track, parent=ref.parent)
    # coloc_fg.metrics.ate, in its two steps: the pairs are drawn below
    ref, est = associate(ref, est, max_diff=args.t_max_diff, offset=args.t_offset,
                         method=args.association)
    res = ate_paired(ref, est, args.align)
    figures = [v for v in res.summary().values() if isinstance(v, float)]
    if not all(math.isfinite(v) for v in figures):
        raise ColocError(f"the errors of {args.est} against {args.ref} are not finite: the "
                         "values overflow; check the files' units")
    shown = est if res.align == AlignMode.NONE else apply_alignment(est, res.transform,
                                                                     res.scale)
    if plot is not None:
        _plot(plot, ref, shown, res, f"{Path(args.est).name} against {Path(args.ref).name} "
              f"{ALIGN_LABELS[args.align]}")
    if recording is not None:
        _record(recording, ref, shown, res)
    written = [str(p) for p in (plot, recording) if p is not None]
    if args.json:
        out = {"ref": args.ref, "est": args.est, **res.summary()}
        if clock is not None:
            out.update(clock_offset_s=float(clock.offset_at(est.stamps[len(est) // 2])),
                       clock_drift_ppm=clock.drift_ppm,
                       clock_reestimated=not args.keep_clock_offset)
        out["transform"] = res.transform.tolist()
        if written:
            out["files"] = written
        print(json.dumps(out))
        return 0
    if clock is not None:
        how = ("the calibration's" if args.keep_clock_offset else
               "re-estimated on these files; --keep-clock-offset keeps the calibration's")
        print(f"clock offset {1000 * clock.offset_at(est.stamps[len(est) // 2]):.2f} ms in the "
              f"middle of EST, drift {clock.drift_ppm:.1f} ppm ({how}{note})")
    print("APE w.r.t. translation part (m)")
    print(ALIGN_LABELS[args.align])
    print(f"matched {res.matched} pose pairs (max. time diff {args.t_max_diff} s, "
          f"offset {args.t_offset} s)")
    if args.align == "sim3":
        print(f"scale {res.scale:.6f}")
    print()
    for key in ("max", "mean", "median", "min", "rmse", "std"):
        print(f"{key:>10}\t{getattr(res, key + '_m'):.6f}")
    print()
    print("APE w.r.t. rotation angle (deg)")
    for key in ("max", "mean", "median", "rmse"):
        print(f"{key:>10}\t{getattr(res, 'rot_' + key + '_deg'):.6f}")
    if written:
        print("\nwrote " + ", ".join(written))
    return 0


def _run_clock(cal: CalibrationResult, headset: Trajectory, reference: Trajectory
               ) -> tuple[ClockModel, str]:
    """The clock of this run: the graph with the calibration's ``body_T_eye`` held (and the
    noise it was made with, if the file says), its drift searched from the calibration's;
    and what it says of the drift."""
    res = reestimate_clock(cal, headset, reference)
    return res.clock, ("" if res.clock_drift_sigma_ppm is not None else
                       "; the drift is the calibration's: these files do not resolve one")


def _add_calibrate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate",
        help="calibrate body_T_eye, the clock offset and the room alignment from recordings",
        description="Calibrate the fixed offset between a mocap body (or robot tool) and the "
        "headset's eye, the clock offset between the two recordings and the room alignment, "
        "and write them as YAML for coloc-fg eval --calibration.",
    )
    p.add_argument("headset", help="headset recording (its own tracking)")
    p.add_argument("mocap", help="mocap (or robot) recording of the body on the headset")
    p.add_argument("--headset-format", required=True, help="e.g. quest-raw")
    p.add_argument("--mocap-format", required=True, help="e.g. rosbag:/my_ur5e/endeffpos")
    p.add_argument("--method", default="graph",
                   choices=[m.value for m in CalibrationMethod if not m.needs_corners],
                   help="calibration method (default: graph, the factor graph)")
    p.add_argument("--clock-offset", type=float, metavar="S",
                   help="mocap clock minus headset clock [s] (default: estimated, with its "
                   "drift on a recording of 90 s or more)")
    p.add_argument("--noise", default="data", choices=NOISE_SOURCES,
                   help="the graph's noise: fitted to the recording (data, default) or the "
                   "built-in constants, a Quest 2's and a mocap's (model)")
    p.add_argument("--out", required=True, metavar="CAL.yaml", help="where to write it")
    p.set_defaults(func=_cmd_calibrate)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    headset = read_trajectory(args.headset, args.headset_format)
    mocap = read_trajectory(args.mocap, args.mocap_format)
    res = calibrate(headset, mocap, args.method, clock_offset_s=args.clock_offset,
                    noise=args.noise)
    save_calibration(args.out, res, {"headset": str(args.headset), "mocap": str(args.mocap)})
    pos = res.body_T_eye[:3, 3]
    print(f"{args.method}: body_T_eye translation ({pos[0]:.4f}, {pos[1]:.4f}, {pos[2]:.4f}) m, "
          f"clock offset {1000 * res.clock_offset_s:.2f} ms (drift {res.clock_drift_ppm:.1f} "
          f"ppm), residual {1000 * res.residual_rmse_m:.2f} mm over {res.pairs} pairs "
          f"-> {args.out}")
    if res.body_T_eye_cov is not None:
        sd = np.sqrt(np.diag(res.body_T_eye_cov))
        print(f"  sigma: translation ({1000 * sd[3]:.2f}, {1000 * sd[4]:.2f}, "
              f"{1000 * sd[5]:.2f}) mm, rotation {np.degrees(sd[:3]).max():.4f} deg, clock "
              + (f"offset {1000 * res.clock_offset_sigma_s:.3f} ms" if res.clock_offset_sigma_s
                 else "offset not resolved by the curvature"))
    if res.noise is not None:
        n = res.noise
        print(f"  noise ({res.noise_source}): reference {1000 * n['meas_pos_m']:.3f} mm / "
              f"{n['meas_rot_deg']:.4f} deg, headset {1000 * n['headset_pos_m']:.3f} mm / "
              f"{n['headset_rot_deg']:.4f} deg, drift {1000 * n['drift_pos_per_sqrt_s_m']:.3f} "
              f"mm/sqrt(s) + {1000 * n['drift_pos_per_sqrt_m_m']:.3f} mm/sqrt(m), "
              f"{n['drift_yaw_per_sqrt_s_deg']:.4f} deg/sqrt(s) + "
              f"{n['drift_yaw_per_sqrt_m_deg']:.4f} deg/sqrt(m)")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_eval(sub)
    _add_calibrate(sub)
