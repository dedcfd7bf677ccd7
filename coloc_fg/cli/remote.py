"""``coloc-fg remote TRACE --method M [--rate-hz R] --out FILE.csv``: render the other users
of a recorded packet trace (:mod:`coloc_fg.io.packet_trace`) as a receiver would have, by one
of the rendering methods of :mod:`coloc_fg.sharing`."""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..clock_sync import ClockMap, estimate_clock
from ..errors import ColocError
from ..io.packet_trace import read_packet_trace
from ..output_folder import atomic_write
from ..sharing import RenderMethod, SharingSpec, render

RENDERED_COLUMNS = ("sender", "t_s", "body", "x", "y", "z", "qx", "qy", "qz", "qw")


def _add_remote(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "remote",
        help="render the users of a recorded packet trace as a receiver would",
        description="Render every sender of a recorded packet trace (a folder with "
        "packets.csv and pings.csv) at the receiver's frames, from the packets that had "
        "arrived by each, with one rendering method; write sender,t_s,body,x,y,z,qx,qy,qz,qw "
        "(receiver clock; world frame, metres, quat_xyzw).",
    )
    p.add_argument("trace", metavar="TRACE", help="the trace folder")
    p.add_argument("--method", choices=[m.value for m in RenderMethod],
                   default=SharingSpec().method.value)
    p.add_argument("--rate-hz", type=float, default=90.0,
                   help="the receiver's frame rate (default 90 Hz)")
    p.add_argument("--out", required=True, metavar="FILE.csv")
    p.add_argument("--force", action="store_true", help="replace an existing --out")
    p.set_defaults(func=_cmd_remote)


def _cmd_remote(args: argparse.Namespace) -> int:
    if not 1.0 <= args.rate_hz <= 1000.0:
        raise ColocError(f"--rate-hz: expected 1-1000 Hz, got {args.rate_hz}")
    out = Path(args.out)
    if out.exists() and not args.force:
        raise ColocError(f"--out {out}: exists; choose another or pass --force to replace it")
    if not out.parent.is_dir():
        raise ColocError(f"--out {out}: no folder {out.parent}")
    packets, pings = read_packet_trace(args.trace)
    spec = SharingSpec()
    text = io.StringIO(newline="")
    w = csv.writer(text, lineterminator="\n")
    w.writerow(RENDERED_COLUMNS)
    method = RenderMethod(args.method)
    for sender, log in packets.items():
        clock = estimate_clock(pings[sender], log.capture_s, log.arrival_s,
                               spec.clock_window_s) if sender in pings else ClockMap.exact()
        frames = np.arange(log.arrival_s[0], log.arrival_s[-1], 1.0 / args.rate_hz)
        seen = render(log, clock, frames, method, spec)
        ok = np.isfinite(seen[:, 0, 0, 3])
        pos, quat = geo.to_pos_quat_xyzw(seen[ok])
        for k, t in enumerate(frames[ok]):
            for b, body in enumerate(log.bodies):
                w.writerow([sender, repr(float(t)), body,
                            *(repr(float(v)) for v in (*pos[k, b], *quat[k, b]))])
        print(f"{sender}: {len(log)} packets, {int(ok.sum())} frames rendered ({method})")
    atomic_write(out, text.getvalue().encode())
    print(f"wrote {out}")
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    _add_remote(sub)
