"""The ``coloc-fg`` command.

Every :class:`~coloc_fg.errors.ColocError` is printed as one line ``coloc-fg: error: ...`` on
stderr with exit status 2 (as argparse does for bad arguments); no traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

from .alignment import AlignMode
from .calibration import CalibrationMethod, calibrate, load_calibration, save_calibration
from .config import dump_config, load_config
from .errors import ColocError, ConfigError
from .experiment import CellStore, plan, run_experiment, write_outputs
from .io import read_trajectory
from .io.qtm_emulator import QtmEmulator
from .metrics import ate
from .output_folder import OutputFolder
from .sim.report import print_table, simulate_protocol_report
from .version import __version__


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
                   "the mocap implies (body_T_eye and clock offset of coloc-fg calibrate); "
                   "with --align none the calibration's room alignment is applied to EST")
    p.add_argument("--normalize-quaternions", action="store_true",
                   help="accept quaternions whose norm is not 1 (within 1e-3) and normalise "
                   "them (default: an error naming the line)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_eval)


def _cmd_eval(args: argparse.Namespace) -> int:
    options = {"normalize": True} if args.normalize_quaternions else {}
    ref = read_trajectory(args.ref, args.ref_format, **options)
    est = read_trajectory(args.est, args.est_format, **options)
    if args.calibration:
        cal = load_calibration(args.calibration)
        # the eye pose the mocap implies, on the headset's clock
        ref = ref.shifted(-cal.clock_offset_s).compose(cal.body_T_eye, child="eye")
        if args.align == "none":
            est = est.premultiply(cal.world_T_track, parent=ref.parent)
    res = ate(ref, est, align=args.align, t_max_diff=args.t_max_diff, t_offset=args.t_offset,
              association=args.association)
    figures = [v for v in res.summary().values() if isinstance(v, float)]
    if not all(math.isfinite(v) for v in figures):
        raise ColocError(f"the errors of {args.est} against {args.ref} are not finite: the "
                         "values overflow; check the files' units")
    if args.json:
        out = {"ref": args.ref, "est": args.est, **res.summary()}
        out["transform"] = res.transform.tolist()
        print(json.dumps(out))
        return 0
    label = {"none": "(not aligned)", "se3": "(with SE(3) Umeyama alignment)",
             "sim3": "(with Sim(3) Umeyama alignment)",
             "posyaw": "(with position + yaw alignment)",
             "origin": "(with origin alignment)"}[args.align]
    print("APE w.r.t. translation part (m)")
    print(label)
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
    return 0


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate the paper's protocol and print what the headsets and mocap deliver",
        description="Simulate the paper's evaluation protocol (line, patrol, circle, "
        "multi-user) with the default headset SLAM and mocap models, and print the table of "
        "what each user's inputs look like against the ground truth.",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default: 0)")
    p.add_argument("--rate-hz", type=float, default=100.0,
                   help="headset rate [Hz], 60-120 (default: 100)")
    p.add_argument("--repetitions", type=int, default=10,
                   help="repetitions of each single-user motion (default: 10)")
    p.add_argument("--users", type=int, default=2, help="users in multi_user (default: 2)")
    p.add_argument("--scenario", action="append",
                   help="only these scenarios (repeatable; default: all)")
    p.add_argument("--json", action="store_true", help="print one JSON object per row")
    p.set_defaults(func=_cmd_simulate)


def _cmd_simulate(args: argparse.Namespace) -> int:
    rows = simulate_protocol_report(
        seed=args.seed, rate_hz=args.rate_hz, repetitions=args.repetitions,
        n_users=args.users, scenarios=args.scenario,
    )
    if args.json:
        for row in rows:
            print(json.dumps(row))
    else:
        print_table(rows)
    return 0


def _add_run(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="run an experiment config: every strategy side by side",
        description="Run an experiment (scenarios x seeds x strategies) and print the tables "
        "of the paper's Tables 1 and 2, one column per strategy. Without CONFIG the built-in "
        "defaults run (the paper's protocol, one seed).",
    )
    p.add_argument("config", nargs="?", help="experiment YAML file (default: built-in)")
    p.add_argument("--out", help="results folder (default: results/<experiment>)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one config value, e.g. --set seeds=[0,1,2] (repeatable)")
    p.add_argument("--force", action="store_true",
                   help="replace the results in an --out folder made by coloc-fg (only the "
                   "files it wrote there)")
    p.add_argument("--resume", action="store_true",
                   help="finish an interrupted run in --out: reuse the cells it finished, "
                   "compute the rest (the same config)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config, args.set)
    folder = OutputFolder.open(Path(args.out or f"results/{cfg.experiment}"), force=args.force,
                               resume=args.resume)
    cells = plan(cfg)
    try:
        folder.begin(dump_config(cfg))
        bar = None
        if not args.quiet and sys.stderr.isatty():
            from tqdm import tqdm

            bar = tqdm(total=len(cells), unit="cell", file=sys.stderr)

        def progress(cell, result) -> None:
            if bar is not None:
                bar.set_description(cell.label)
                bar.update(1)

        result = run_experiment(cfg, on_cell=progress, store=CellStore(folder))
        if bar is not None:
            bar.close()
        tables = write_outputs(folder.staging, cfg, result.rows, result.calibration_rows,
                               result.figures)
        written = folder.publish()
    except BaseException:
        kept = folder.abandon()
        if kept:
            print(f"coloc-fg: {kept} of {len(cells)} cells finished are kept in {folder.path}; "
                  "run the same command with --resume to finish", file=sys.stderr)
        raise
    if result.reused:
        print(f"resumed: {result.reused} of {len(cells)} cells reused from {folder.path}",
              file=sys.stderr)
    print(tables)
    print(f"wrote {len(result.rows)} rows; files: " + ", ".join(str(f) for f in written))
    return 0


def _add_replay(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="serve recordings over the QTM real-time protocol (a QTM emulator)",
        description="Replay recordings as 6D bodies of a QTM real-time server (protocol 1.25, "
        "little-endian): labs rehearse without the hardware. Runs until interrupted.",
    )
    p.add_argument("recording", nargs="+", help="recording file(s), one body each")
    p.add_argument("--format", required=True, help="reader format, e.g. tum, qtm-tsv:Head")
    p.add_argument("--body", action="append", help="body name per recording (default: the "
                   "trajectory's child frame)")
    p.add_argument("--port", type=int, default=22223, help="TCP port (default 22223; 0: any)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on")
    p.add_argument("--speed", type=float, default=1.0,
                   help="1 real time, 2 twice as fast, 0 as fast as possible")
    p.add_argument("--rate-hz", type=float, help="frame rate (default: the recording's)")
    p.set_defaults(func=_cmd_replay)


def _cmd_replay(args: argparse.Namespace) -> int:
    import asyncio

    if not 0 <= args.port <= 65535:
        raise ConfigError(f"--port {args.port}: expected a TCP port, 0-65535 (0: any free one)")
    if args.speed < 0 or not math.isfinite(args.speed):
        raise ConfigError(f"--speed {args.speed}: expected 0 (as fast as the client reads) or "
                          "a positive factor of real time")
    if args.rate_hz is not None and not 0 < args.rate_hz <= 10000:
        raise ConfigError(f"--rate-hz {args.rate_hz}: expected a frame rate in (0, 10000] Hz")
    trajs = [read_trajectory(path, args.format) for path in args.recording]
    names = args.body or [t.child for t in trajs]
    if len(names) != len(trajs) or len(set(names)) != len(names):
        raise ConfigError(f"--body: give one distinct name per recording ({len(trajs)}), got "
                          f"{names}")
    emu = QtmEmulator(dict(zip(names, trajs, strict=True)), rate_hz=args.rate_hz,
                      speed=args.speed, host=args.host, port=args.port)

    async def serve() -> None:
        host, port = await emu.start()
        print(f"replaying {len(emu.stamps)} frames of {', '.join(names)} at "
              f"{emu.rate:.1f} Hz on {host}:{port} (QTM RT 1.25)", flush=True)
        await emu.serve_forever()

    try:
        asyncio.run(serve())
    except OSError as exc:
        raise ConfigError(f"--port {args.port}: cannot listen ({exc.strerror})") from None
    return 0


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
    p.add_argument("--method", default="graph", choices=[m.value for m in CalibrationMethod],
                   help="calibration method (default: graph, the factor graph)")
    p.add_argument("--clock-offset", type=float, metavar="S",
                   help="mocap clock minus headset clock [s] (default: estimated)")
    p.add_argument("--out", required=True, metavar="CAL.yaml", help="where to write it")
    p.set_defaults(func=_cmd_calibrate)


def _cmd_calibrate(args: argparse.Namespace) -> int:
    headset = read_trajectory(args.headset, args.headset_format)
    mocap = read_trajectory(args.mocap, args.mocap_format)
    res = calibrate(headset, mocap, args.method, clock_offset_s=args.clock_offset)
    save_calibration(args.out, res, {"headset": str(args.headset), "mocap": str(args.mocap)})
    pos = res.body_T_eye[:3, 3]
    print(f"{args.method}: body_T_eye translation ({pos[0]:.4f}, {pos[1]:.4f}, {pos[2]:.4f}) m, "
          f"clock offset {1000 * res.clock_offset_s:.2f} ms, residual "
          f"{1000 * res.residual_rmse_m:.2f} mm over {res.pairs} pairs -> {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coloc-fg",
        description="Co-located multi-user VR: headset SLAM aligned to motion capture.",
    )
    parser.add_argument("--version", action="version", version=f"coloc-fg {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_run(sub)
    _add_simulate(sub)
    _add_eval(sub)
    _add_calibrate(sub)
    _add_replay(sub)
    return parser


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> str:
    return f"coloc-fg: warning: {message}\n"


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the program is, so that it cleans up as on Ctrl-C."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _raise_interrupted(signum: int, frame: object) -> None:
    raise Interrupted(signum)


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    warnings.formatwarning = _one_line_warning
    parser = build_parser()
    args = parser.parse_args(argv)
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, _raise_interrupted)
    try:
        return int(args.func(args))
    except ColocError as exc:
        print(f"coloc-fg: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        signum = exc.signum if isinstance(exc, Interrupted) else signal.SIGINT
        print(f"coloc-fg: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + signum
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
