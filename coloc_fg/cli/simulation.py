"""``coloc-fg simulate`` (what the simulated inputs look like) and ``coloc-fg replay`` (a QTM
emulator serving recordings)."""

from __future__ import annotations

import argparse
import json
import math

from ..errors import ConfigError
from ..io import read_trajectory
from ..io.qtm_emulator import QtmEmulator
from ..sim.report import print_table, simulate_protocol_report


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


def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_simulate(sub)
    _add_replay(sub)
