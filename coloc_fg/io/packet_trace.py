"""Recorded packet traces: what a receiver got from the other users, to replay through
:mod:`coloc_fg.sharing`.

A trace is a folder of two CSV files (comma-separated, a header line, ``#`` comments):

``packets.csv``: one line per body of each pose packet received::

    sender,arrival_s,capture_s,body,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz

``arrival_s`` on the receiver's clock, ``capture_s`` on the sender's; the pose in the shared
(world) frame, right-handed, Z up, metres, ``quat_xyzw``; the velocity (linear m/s, angular
rad/s, world frame) may be left empty (all six), and is then differenced from the packets.
The lines of one packet (same sender, arrival and capture) must list the same bodies as the
sender's first packet.

``pings.csv`` (optional): one line per ping answered by a sender::

    sender,t1_s,t2_s,t3_s,t4_s

``t1_s``/``t4_s`` (ping sent, reply received) on the receiver's clock, ``t2_s``/``t3_s`` on
the sender's. Without it, the receiver's clock is taken to be the senders'.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..clock_sync import PingLog
from ..errors import FormatError
from ..sharing import PacketLog
from ._text import check_values, parse_floats, read_text

PACKET_COLUMNS = ("sender", "arrival_s", "capture_s", "body", "x", "y", "z", "qx", "qy", "qz",
                  "qw", "vx", "vy", "vz", "wx", "wy", "wz")
PING_COLUMNS = ("sender", "t1_s", "t2_s", "t3_s", "t4_s")


def _rows(path: Path, columns: tuple[str, ...]) -> list[tuple[int, list[str]]]:
    lines = [(n, line) for n, line in enumerate(read_text(path).splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines or tuple(f.strip() for f in lines[0][1].split(",")) != columns:
        raise FormatError(path, f"expected the header {','.join(columns)}",
                          line=lines[0][0] if lines else 1)
    out = []
    for n, line in lines[1:]:
        fields = [f.strip() for f in next(csv.reader([line]))]
        if len(fields) != len(columns):
            raise FormatError(path, f"{len(fields)} fields; expected {len(columns)}: "
                              f"{','.join(columns)}", line=n)
        out.append((n, fields))
    return out


def _packets(path: Path) -> dict[str, PacketLog]:
    per_sender: dict[str, dict[tuple[float, float], list]] = {}
    bodies: dict[str, list[str]] = {}
    for n, f in _rows(path, PACKET_COLUMNS):
        stamps = parse_floats(path, n, f[1:3], "arrival_s and capture_s in seconds", first=2)
        pose = parse_floats(path, n, f[4:11], "a position [m] and a unit quaternion xyzw",
                            first=5)
        check_values(path, [n], np.array(stamps[:1]), np.array(pose[:3]), np.array(pose[3:]))
        vel = f[11:]
        if all(v == "" for v in vel):
            velocity = [np.nan] * 6
        else:
            velocity = parse_floats(path, n, vel, "a velocity (six numbers, or all empty)",
                                    first=12)
        packet = per_sender.setdefault(f[0], {}).setdefault((stamps[0], stamps[1]), [])
        if f[3] in [b for b, *_ in packet]:
            raise FormatError(path, f"body {f[3]!r} twice in one packet of {f[0]!r}", line=n)
        packet.append((f[3], n, pose, velocity))
    out = {}
    for sender, packets in per_sender.items():
        first = next(iter(packets.values()))
        bodies[sender] = [b for b, *_ in first]
        arrival, capture, poses, velocity = [], [], [], []
        for (a, c), rows in packets.items():
            if sorted(b for b, *_ in rows) != sorted(bodies[sender]):
                raise FormatError(path, f"a packet of {sender!r} has bodies "
                                  f"{[b for b, *_ in rows]}; its first had {bodies[sender]}",
                                  line=rows[0][1])
            by_body = {b: (pose, vel) for b, _, pose, vel in rows}
            arrival.append(a)
            capture.append(c)
            poses.append([geo.from_pos_quat_xyzw(by_body[b][0][:3], by_body[b][0][3:])
                          for b in bodies[sender]])
            velocity.append([by_body[b][1] for b in bodies[sender]])
        out[sender] = PacketLog(np.array(arrival), np.array(capture), np.array(poses),
                                np.array(velocity), tuple(bodies[sender]))
    return out


def _pings(path: Path) -> dict[str, PingLog]:
    per_sender: dict[str, list[list[float]]] = {}
    for n, f in _rows(path, PING_COLUMNS):
        t = parse_floats(path, n, f[1:], "four stamps in seconds", first=2)
        if t[3] < t[0] or t[2] < t[1]:
            raise FormatError(path, "a reply cannot come back before its ping was sent "
                              "(expected t4_s >= t1_s and t3_s >= t2_s)", line=n)
        per_sender.setdefault(f[0], []).append(t)
    return {s: PingLog(*np.array(rows).T) for s, rows in per_sender.items()}


def read_packet_trace(folder: str | Path) -> tuple[dict[str, PacketLog], dict[str, PingLog]]:
    """A trace folder's packets and pings per sender (no pings: an empty dict)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FormatError(folder, "expected a trace folder holding packets.csv (and pings.csv)")
    packets = _packets(folder / "packets.csv")
    pings = _pings(folder / "pings.csv") if (folder / "pings.csv").exists() else {}
    unknown = sorted(set(pings) - set(packets))
    if unknown:
        raise FormatError(folder / "pings.csv", f"pings of {unknown}, who sent no packets "
                          f"(senders: {sorted(packets)})")
    return packets, pings


def write_packet_trace(folder: str | Path, packets: dict[str, PacketLog],
                       pings: dict[str, PingLog] | None = None) -> None:
    """Write a trace folder that :func:`read_packet_trace` reads back to the same values."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = io.StringIO(newline="")
    w = csv.writer(out, lineterminator="\n")
    w.writerow(PACKET_COLUMNS)
    for sender, log in packets.items():
        pos, quat = geo.to_pos_quat_xyzw(log.poses)
        for k in range(len(log)):
            for b, body in enumerate(log.bodies):
                vel = ["" if not np.isfinite(v) else repr(float(v)) for v in log.velocity[k, b]]
                w.writerow([sender, repr(float(log.arrival_s[k])), repr(float(log.capture_s[k])),
                            body, *(repr(float(v)) for v in (*pos[k, b], *quat[k, b])), *vel])
    (folder / "packets.csv").write_text(out.getvalue())
    if pings:
        out = io.StringIO(newline="")
        w = csv.writer(out, lineterminator="\n")
        w.writerow(PING_COLUMNS)
        for sender, log in pings.items():
            for row in zip(log.t1_s, log.t2_s, log.t3_s, log.t4_s, strict=True):
                w.writerow([sender, *(repr(float(v)) for v in row)])
        (folder / "pings.csv").write_text(out.getvalue())
