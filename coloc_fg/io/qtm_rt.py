"""Live Qualisys link over the QTM real-time protocol 1.25 (little-endian TCP, port 22223).

:class:`QtmSource` connects with the official ``qtm-rt`` SDK, reads the 6D body names from
``GetParameters 6D``, streams ``6D`` (or ``6DEuler``) and delivers, per named body, samples with
QTM's frame timestamp and the local arrival time.

- A dropped connection is re-established with exponential back-off (50 ms doubling to 2 s),
  at most ``max_reconnects`` tries per outage, and reported as a :class:`Gap` (when, the last
  frame before and the first after).
- A server that restarted (frame numbers or timestamps going backwards) is reported as a
  :class:`Restart` and starts a new segment: :meth:`QtmSource.stream` gives the newest one,
  :meth:`QtmSource.streams` each.

The server side, for rehearsals and tests, is :mod:`coloc_fg.io.qtm_emulator`; the wire
format is :mod:`coloc_fg.io.qtm_protocol`.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..mocap import MocapStream
from .qtm_protocol import EULER_ORDER, QtmError


@dataclass(frozen=True)
class Gap:
    """A lost connection: when it went, when it came back, the frame numbers around it."""

    lost_at: float  #: local time [s]
    back_at: float
    last_frame: int
    next_frame: int


@dataclass(frozen=True)
class Restart:
    """The server started its frames again (a restart of QTM or of the replay): a new
    segment begins at sample ``index``."""

    at: float  #: local time [s]
    last_frame: int  #: the last frame before
    first_frame: int  #: the first frame after
    index: int  #: the first sample of the new segment


@dataclass
class QtmSource:
    """Reads 6D bodies from a QTM real-time server with the official SDK."""

    host: str = "127.0.0.1"
    port: int = 22223
    euler: bool = False
    frequency_hz: float | None = None  #: None: all frames
    version: str = "1.25"
    backoff_s: tuple[float, float] = (0.05, 2.0)  #: first and longest reconnect wait
    clock: Callable[[], float] = time.time
    names: list[str] = field(default_factory=list)
    frames: list[int] = field(default_factory=list)
    qtm_stamps: list[float] = field(default_factory=list)
    arrivals: list[float] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)
    gaps: list[Gap] = field(default_factory=list)
    restarts: list[Restart] = field(default_factory=list)
    #: (local time [s], what) of each packet the SDK could not parse; the connection is
    #: then dropped and re-established, and the outage reported as a gap
    malformed: list[tuple[float, str]] = field(default_factory=list)

    async def _connect(self):
        import qtm_rt

        conn = await qtm_rt.connect(self.host, self.port, version=self.version,
                                    on_disconnect=self._on_disconnect)
        if conn is None:
            raise QtmError(f"cannot connect to QTM at {self.host}:{self.port}")
        self._guard(conn)
        try:
            xml = await conn.get_parameters(parameters=["6d"])
            names = [n.text or "" for n in ET.fromstring(xml).iter("Name")
                     if n.text is not None]
            if not names:
                raise QtmError(f"QTM at {self.host}:{self.port} reports no 6D bodies")
            if self.names and names != self.names:
                raise QtmError(f"the 6D bodies changed on reconnect: {self.names} -> {names}")
            self.names = names
            frames = ("allframes" if self.frequency_hz is None
                      else f"frequency:{self.frequency_hz:g}")
            await conn.stream_frames(frames=frames,
                                     components=["6deuler" if self.euler else "6d"],
                                     on_packet=self._on_packet)
        except (TimeoutError, qtm_rt.QRTCommandException, ET.ParseError) as exc:
            _close(conn)
            raise QtmError(f"QTM at {self.host}:{self.port} did not answer as QTM does: "
                           f"{exc}") from None
        except BaseException:
            _close(conn)
            raise
        return conn

    def _guard(self, conn) -> None:
        """A packet the SDK cannot parse raises inside its ``data_received``, which asyncio
        would log with a traceback before closing the connection: record it and close the
        connection ourselves (then reconnect, as after any drop)."""
        protocol = conn._protocol  # the SDK's asyncio protocol (not public API)
        receive = protocol.data_received

        def guarded(data: bytes) -> None:
            try:
                receive(data)
            except Exception as exc:  # noqa: BLE001 - whatever the SDK's parser raised
                self.malformed.append((self.clock(), f"{type(exc).__name__}: {exc}"))
                if protocol.transport is not None:
                    protocol.transport.close()

        protocol.data_received = guarded

    def _on_disconnect(self, exc) -> None:
        self._lost.set()

    def _pose(self, pos, rot) -> np.ndarray:
        p = np.array([pos.x, pos.y, pos.z], dtype=float) / 1000.0
        if self.euler:
            ang = np.array([rot.a1, rot.a2, rot.a3], dtype=float)
            if np.all(np.isfinite(ang)) and np.all(np.isfinite(p)):
                return geo.make_pose(Rotation.from_euler(EULER_ORDER, ang,
                                                         degrees=True).as_matrix(), p)
        else:
            m = np.array(rot.matrix, dtype=float).reshape(3, 3, order="F")
            if np.all(np.isfinite(m)) and np.all(np.isfinite(p)):
                return geo.make_pose(geo.orthonormalize(m), p)
        return np.full((4, 4), np.nan)

    def _on_packet(self, packet) -> None:
        arrival = self.clock()
        _, bodies = packet.get_6d_euler() if self.euler else packet.get_6d()
        poses = np.array([self._pose(pos, rot) for pos, rot in bodies]).reshape(-1, 4, 4)
        frame, stamp = packet.framenumber, packet.timestamp / 1e6
        if self._open_gap is not None:
            lost_at, back_at, last = self._open_gap
            self.gaps.append(Gap(lost_at, back_at, last, frame))
            self._open_gap = None
        if self.frames and (frame <= self.frames[-1] or stamp < self.qtm_stamps[-1]):
            self.restarts.append(Restart(arrival, self.frames[-1], frame, len(self.frames)))
        self.frames.append(frame)
        self.qtm_stamps.append(stamp)
        self.arrivals.append(arrival)
        self.poses.append(poses)
        self._got.set()

    async def run(self, max_frames: int | None = None, idle_timeout_s: float = 2.0,
                  max_reconnects: int = 20) -> None:
        """Stream until ``max_frames`` arrived, or nothing arrived for ``idle_timeout_s``
        (NoMoreData, or QTM stopped), reconnecting after drops (at most ``max_reconnects``
        tries per outage)."""
        self._lost = asyncio.Event()
        self._got = asyncio.Event()
        self._open_gap: tuple[float, float, int] | None = None
        conn = await self._connect()
        try:
            while max_frames is None or len(self.frames) < max_frames:
                self._got.clear()
                got = asyncio.create_task(self._got.wait())
                lost = asyncio.create_task(self._lost.wait())
                done, pending = await asyncio.wait({got, lost}, timeout=idle_timeout_s,
                                                   return_when=asyncio.FIRST_COMPLETED)
                for task in pending:
                    task.cancel()
                if lost in done:
                    conn = await self._reconnect(max_reconnects)
                elif not done:
                    break  # idle: the stream is over
        finally:
            if conn.has_transport():
                with contextlib.suppress(Exception):
                    await conn.stream_frames_stop()
            _close(conn)

    async def _reconnect(self, max_reconnects: int):
        """A new connection after a drop; the outage is reported as a :class:`Gap` when the
        next frame arrives."""
        lost_at = self.clock()
        last = self.frames[-1] if self.frames else 0
        wait = self.backoff_s[0]
        for _ in range(max_reconnects):
            await asyncio.sleep(wait)
            self._lost = asyncio.Event()
            self._open_gap = (lost_at, self.clock(), last)
            try:
                return await self._connect()
            except QtmError:
                wait = min(2 * wait, self.backoff_s[1])
        raise QtmError(f"lost QTM at {self.host}:{self.port} and could not reconnect after "
                       f"{max_reconnects} tries")

    def _segments(self) -> list[slice]:
        bounds = [0, *(r.index for r in self.restarts), len(self.frames)]
        return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]

    def streams(self, body: str) -> list[MocapStream]:
        """The samples of one body, a :class:`~coloc_fg.mocap.MocapStream` per segment
        (capture stamps: QTM's clock; arrival: the local clock)."""
        if body not in self.names:
            raise QtmError(f"no 6D body {body!r}; bodies: {', '.join(self.names) or 'none'}")
        b = self.names.index(body)
        out = []
        for seg in self._segments():
            poses = np.array([p[b] for p in self.poses[seg]]).reshape(-1, 4, 4)
            n = len(poses)
            arrival = np.array(self.arrivals[seg], dtype=float)
            out.append(MocapStream(body, np.array(self.qtm_stamps[seg], dtype=float),
                                   np.maximum.accumulate(arrival) if n else arrival, poses,
                                   np.all(np.isfinite(poses), axis=(1, 2)), np.zeros(n, bool),
                                   np.zeros(n, bool)))
        return out

    def stream(self, body: str) -> MocapStream:
        """The newest segment's samples of one body (see :meth:`streams`)."""
        return self.streams(body)[-1]


def _close(conn) -> None:
    """Close a connection whether or not it is still alive (the SDK's ``disconnect`` fails on
    a connection already lost)."""
    if conn.has_transport():
        conn.disconnect()
