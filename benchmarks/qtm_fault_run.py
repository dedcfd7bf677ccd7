"""The long fault run of the live link: a 10-minute recording streamed by the QTM emulator to
the client while the server drops the connection at random moments, restarts, stalls for
seconds and sends a malformed packet. Prints what was injected, what the client reported,
and whether every frame outside the reported gaps arrived exactly once, in order.

    python benchmarks/qtm_fault_run.py [--minutes 10] [--speed 20] [--seed 0] [--json]

(``--speed`` times real time; 0 streams as fast as the client reads and loses nothing.
tests/io/test_qtm_emulator.py runs a one-minute version.)
"""

from __future__ import annotations

import argparse
import asyncio
import json
import time

import numpy as np

from coloc_fg import geometry as geo
from coloc_fg.io.qtm_emulator import QtmEmulator, fault_report
from coloc_fg.io.qtm_rt import QtmSource
from coloc_fg.trajectory import Trajectory


def recording(minutes: float, rng: np.random.Generator) -> Trajectory:
    n = int(minutes * 60 * 100)
    t = np.arange(n) / 100.0
    xi = np.sin(2 * np.pi * rng.uniform(0.05, 0.5, 6) * t[:, None] + rng.uniform(0, 6, 6))
    return Trajectory(t, geo.exp(xi * [0.5, 0.4, 1.2, 2.0, 1.5, 0.3]), "qtm", "Head")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    traj = recording(args.minutes, rng)
    n = len(traj)
    kinds = ["drop"] * 5 + ["stall:2", "stall:3", "malformed", "restart"]
    at = np.sort(rng.choice(np.arange(500, n - 500), len(kinds), replace=False))
    faults = dict(zip(at.tolist(), rng.permutation(kinds).tolist(), strict=True))

    async def go():
        emu = QtmEmulator({"Head": traj}, speed=args.speed, port=0, faults=faults,
                          restart_s=1.0)
        host, port = await emu.start()
        src = QtmSource(host, port)
        await src.run(idle_timeout_s=5.0)
        await emu.close()
        return emu, src

    t0 = time.monotonic()
    emu, src = asyncio.run(go())
    problems = fault_report(emu, src)
    sent = sum(len(f) for f in emu.sent.values())
    out = {"frames": n, "faults": len(faults), "injected": len(emu.injected),
           "received": len(src.frames), "sent": sent, "gaps": len(src.gaps),
           "restarts": len(src.restarts), "malformed": len(src.malformed),
           "lost_in_gaps": sum(g.next_frame - g.last_frame - 1 for g in src.gaps
                               if g.next_frame > g.last_frame),
           "seconds": round(time.monotonic() - t0, 1), "consistent": not problems,
           "problems": problems}
    if args.json:
        print(json.dumps(out))
    else:
        for key, value in out.items():
            print(f"{key:>14}: {value}")


if __name__ == "__main__":
    main()
