"""Live Qualisys link over the QTM real-time protocol 1.25 (little-endian TCP, port 22223).

:class:`QtmSource` connects with the official ``qtm-rt`` SDK, reads the 6D body names from
``GetParameters 6D``, streams ``6D`` (or ``6DEuler``) and delivers, per named body, samples with
QTM's frame timestamp and the local arrival time. A dropped connection is re-established with
exponential back-off, and every gap is reported.

:class:`QtmEmulator` is a QTM real-time server that replays recorded trajectories (any reader's
output) at real time, faster, or as fast as possible: labs rehearse without the hardware, and
tests use it. It speaks what the SDK needs: the welcome string, ``Version``, ``ByteOrder``,
``GetParameters 6D`` (XML), ``StreamFrames AllFrames|Frequency:n 6D|6DEuler``,
``StreamFrames Stop``, data packets, and NoMoreData after the last frame.

Units and axes: QTM sends millimetres in its own axes (Z up by default, as the internal frame);
6D rotation matrices are 9 floats column by column; 6D Euler angles are degrees, intrinsic
X-Y-Z (QTM's default roll, pitch, yaw definition). A body not tracked in a frame is NaN.
"""

from __future__ import annotations

import asyncio
import contextlib
import struct
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .. import geometry as geo
from ..errors import ColocError
from ..mocap import MocapStream
from ..trajectory import Trajectory

HEADER = struct.Struct("<II")
DATA = struct.Struct("<qII")
COMPONENT = struct.Struct("<II")
BODIES = struct.Struct("<ihh")
POS = struct.Struct("<3f")
ROT = struct.Struct("<9f")
EULER = struct.Struct("<3f")
PACKET_ERROR, PACKET_COMMAND, PACKET_XML, PACKET_DATA, PACKET_NO_MORE_DATA = 0, 1, 2, 3, 4
COMPONENT_6D, COMPONENT_6D_EULER = 5, 6
WELCOME = "QTM RT Interface connected"
EULER_ORDER = "XYZ"


class QtmError(ColocError):
    """The QTM link failed (no server, no such body, a protocol error)."""


def _packet(kind: int, payload: bytes) -> bytes:
    return HEADER.pack(HEADER.size + len(payload), kind) + payload


def _text_packet(kind: int, text: str) -> bytes:
    return _packet(kind, text.encode() + b"\0")


# --- the emulator -------------------------------------------------------------------------


def frames_from_trajectories(bodies: dict[str, Trajectory], rate_hz: float | None = None
                             ) -> tuple[np.ndarray, np.ndarray]:
    """A common frame grid for several bodies: stamps (F,) and poses (F, B, 4, 4), NaN where a
    body is outside its recording or in a gap longer than two frames."""
    if not bodies:
        raise QtmError("nothing to replay: no bodies")
    first = next(iter(bodies.values()))
    rate = rate_hz or first.rate_hz()
    t0 = min(t.stamps[0] for t in bodies.values())
    t1 = max(t.stamps[-1] for t in bodies.values())
    stamps = t0 + np.arange(int(np.floor((t1 - t0) * rate + 1e-9)) + 1) / rate
    out = np.full((len(stamps), len(bodies), 4, 4), np.nan)
    for b, traj in enumerate(bodies.values()):
        src = traj.deduplicated()
        eps = 1e-6 / rate
        inside = (stamps >= src.stamps[0] - eps) & (stamps <= src.stamps[-1] + eps)
        if len(src) > 1:
            idx = np.clip(np.searchsorted(src.stamps, stamps, side="right"), 1, len(src) - 1)
            inside &= (src.stamps[idx] - src.stamps[idx - 1]) <= 2.0 / rate + 1e-9
        if np.any(inside):
            query = np.clip(stamps[inside], src.stamps[0], src.stamps[-1])
            out[inside, b] = src.interpolate(query).poses
    return stamps, out


def _parameters_xml(names: list[str]) -> str:
    root = ET.Element("QTM_Parameters_Ver_1.25")
    six = ET.SubElement(root, "The_6D")
    ET.SubElement(six, "Bodies").text = str(len(names))
    for name in names:
        body = ET.SubElement(six, "Body")
        ET.SubElement(body, "Name").text = name
        ET.SubElement(body, "Color", R="255", G="0", B="0")
        ET.SubElement(body, "Points")
    euler = ET.SubElement(six, "Euler")
    for tag, axis in zip(("First", "Second", "Third"), EULER_ORDER, strict=True):
        ET.SubElement(euler, tag).text = axis
    return ET.tostring(root, encoding="unicode")


@dataclass
class QtmEmulator:
    """Replays ``bodies`` (internal frame, metres) as a QTM real-time server.

    ``speed`` 1.0 is real time, 2.0 twice as fast, 0 as fast as the client reads.
    ``drop_after_frames``: close each connection after sending that many frames (a flaky
    network); the next connection resumes where the last one stopped.
    """

    bodies: dict[str, Trajectory]
    rate_hz: float | None = None
    speed: float = 1.0
    drop_after_frames: int | None = None
    host: str = "127.0.0.1"
    port: int = 22223
    next_frame: int = 0
    connections: int = 0
    _server: asyncio.AbstractServer | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        self._writers: set[asyncio.StreamWriter] = set()
        self.names = list(self.bodies)
        self.stamps, self.poses = frames_from_trajectories(self.bodies, self.rate_hz)
        self.rate = self.rate_hz or next(iter(self.bodies.values())).rate_hz()

    async def start(self) -> tuple[str, int]:
        self._server = await asyncio.start_server(self._handle, self.host, self.port)
        sock = self._server.sockets[0].getsockname()
        self.host, self.port = sock[0], sock[1]
        return self.host, self.port

    async def close(self) -> None:
        if self._server is not None:
            self._server.close()
            for writer in list(self._writers):
                writer.close()
            await self._server.wait_closed()

    async def serve_forever(self) -> None:
        if self._server is None:
            await self.start()
        assert self._server is not None
        await self._server.serve_forever()

    def data_packet(self, k: int, euler: bool = False) -> bytes:
        """The data packet of frame ``k``: QTM timestamp [us] from the recording's clock."""
        body = [BODIES.pack(len(self.names), 0, 0)]
        for b in range(len(self.names)):
            pose = self.poses[k, b]
            pos = pose[:3, 3] * 1000.0
            if euler:
                ang = (Rotation.from_matrix(pose[:3, :3]).as_euler(EULER_ORDER, degrees=True)
                       if np.all(np.isfinite(pose)) else np.full(3, np.nan))
                body.append(POS.pack(*pos) + EULER.pack(*ang))
            else:
                body.append(POS.pack(*pos) + ROT.pack(*pose[:3, :3].ravel(order="F")))
        comp = b"".join(body)
        ctype = COMPONENT_6D_EULER if euler else COMPONENT_6D
        payload = DATA.pack(int(round(self.stamps[k] * 1e6)), k + 1, 1) \
            + COMPONENT.pack(COMPONENT.size + len(comp), ctype) + comp
        return _packet(PACKET_DATA, payload)

    async def _stream(self, writer: asyncio.StreamWriter, divisor: int, euler: bool,
                      stop: asyncio.Event) -> None:
        sent = 0
        t_start = time.monotonic()
        k0 = self.next_frame
        while self.next_frame < len(self.stamps) and not stop.is_set():
            k = self.next_frame
            if self.speed > 0:
                due = t_start + (self.stamps[k] - self.stamps[k0]) / self.speed
                delay = due - time.monotonic()
                if delay > 0:
                    await asyncio.sleep(delay)
            if (k - k0) % divisor == 0:
                writer.write(self.data_packet(k, euler))
                await writer.drain()
                sent += 1
            self.next_frame += 1
            if self.speed == 0 and sent % 64 == 0:
                await asyncio.sleep(0)
            if self.drop_after_frames and sent >= self.drop_after_frames:
                writer.close()
                return
        if self.next_frame >= len(self.stamps) and not stop.is_set():
            writer.write(_packet(PACKET_NO_MORE_DATA, b""))
            await writer.drain()

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
                      ) -> None:
        self.connections += 1
        self._writers.add(writer)
        writer.write(_text_packet(PACKET_COMMAND, WELCOME))
        stream_task: asyncio.Task | None = None
        stop = asyncio.Event()
        try:
            while True:
                head = await reader.readexactly(HEADER.size)
                size, _ = HEADER.unpack(head)
                text = (await reader.readexactly(size - HEADER.size)).rstrip(b"\0").decode()
                words = text.split()
                cmd = words[0].lower() if words else ""
                if cmd == "version":
                    writer.write(_text_packet(PACKET_COMMAND, f"Version set to {words[1]}"))
                elif cmd == "byteorder":
                    writer.write(_text_packet(PACKET_COMMAND, "Byte order is little endian"))
                elif cmd == "getparameters":
                    writer.write(_text_packet(PACKET_XML, _parameters_xml(self.names)))
                elif cmd == "streamframes" and len(words) >= 2 and words[1].lower() == "stop":
                    stop.set()
                elif cmd == "streamframes" and len(words) >= 3:
                    rate = words[1].lower()
                    divisor = 1
                    if rate.startswith("frequency:"):
                        divisor = max(1, int(round(self.rate / float(rate.split(":")[1]))))
                    elif rate.startswith("frequencydivisor:"):
                        divisor = max(1, int(rate.split(":")[1]))
                    comps = {w.lower() for w in words[2:]}
                    if not comps <= {"6d", "6deuler"}:
                        writer.write(_text_packet(PACKET_ERROR, "Unsupported component"))
                        continue
                    stop = asyncio.Event()
                    stream_task = asyncio.create_task(
                        self._stream(writer, divisor, "6deuler" in comps, stop))
                else:
                    writer.write(_text_packet(PACKET_ERROR, f"Unknown command: {text}"))
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError, asyncio.CancelledError):
            pass
        finally:
            stop.set()
            if stream_task is not None:
                with contextlib.suppress(asyncio.CancelledError, ConnectionError):
                    await stream_task
            self._writers.discard(writer)
            writer.close()


# --- the client ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Gap:
    """A lost connection: when it went, when it came back, the frame numbers around it."""

    lost_at: float  #: local time [s]
    back_at: float
    last_frame: int
    next_frame: int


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

    async def _connect(self):
        import qtm_rt

        conn = await qtm_rt.connect(self.host, self.port, version=self.version,
                                    on_disconnect=self._on_disconnect)
        if conn is None:
            raise QtmError(f"cannot connect to QTM at {self.host}:{self.port}")
        xml = await conn.get_parameters(parameters=["6d"])
        root = ET.fromstring(xml)
        names = [n.text or "" for n in root.iter("Name") if n.text is not None]
        if not names:
            raise QtmError(f"QTM at {self.host}:{self.port} reports no 6D bodies")
        if self.names and names != self.names:
            raise QtmError(f"the 6D bodies changed on reconnect: {self.names} -> {names}")
        self.names = names
        frames = "allframes" if self.frequency_hz is None else f"frequency:{self.frequency_hz:g}"
        await conn.stream_frames(frames=frames,
                                 components=["6deuler" if self.euler else "6d"],
                                 on_packet=self._on_packet)
        return conn

    def _on_disconnect(self, exc) -> None:
        self._lost.set()


    def _on_packet(self, packet) -> None:
        arrival = self.clock()
        if self.euler:
            _, bodies = packet.get_6d_euler()
        else:
            _, bodies = packet.get_6d()
        poses = np.full((len(bodies), 4, 4), np.nan)
        for b, (pos, rot) in enumerate(bodies):
            p = np.array([pos.x, pos.y, pos.z], dtype=float) / 1000.0
            if self.euler:
                ang = np.array([rot.a1, rot.a2, rot.a3], dtype=float)
                if np.all(np.isfinite(ang)) and np.all(np.isfinite(p)):
                    poses[b] = geo.make_pose(
                        Rotation.from_euler(EULER_ORDER, ang, degrees=True).as_matrix(), p)
            else:
                m = np.array(rot.matrix, dtype=float).reshape(3, 3, order="F")
                if np.all(np.isfinite(m)) and np.all(np.isfinite(p)):
                    poses[b] = geo.make_pose(geo.orthonormalize(m), p)
        if self._open_gap is not None:
            lost_at, back_at, last = self._open_gap
            self.gaps.append(Gap(lost_at, back_at, last, packet.framenumber))
            self._open_gap = None
        self.frames.append(packet.framenumber)
        self.qtm_stamps.append(packet.timestamp / 1e6)
        self.arrivals.append(arrival)
        self.poses.append(poses)
        self._got.set()

    async def run(self, max_frames: int | None = None, idle_timeout_s: float = 2.0,
                  max_reconnects: int = 20) -> None:
        """Stream until ``max_frames`` arrived, or nothing arrived for ``idle_timeout_s``
        (NoMoreData, or QTM stopped), reconnecting after drops."""
        self._lost = asyncio.Event()
        self._got = asyncio.Event()
        self._open_gap: tuple[float, float, int] | None = None
        conn = await self._connect()
        reconnects = 0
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
                    lost_at = self.clock()
                    last = self.frames[-1] if self.frames else 0
                    wait = self.backoff_s[0]
                    while True:
                        reconnects += 1
                        if reconnects > max_reconnects:
                            raise QtmError(f"lost QTM at {self.host}:{self.port} and could not "
                                           f"reconnect after {max_reconnects} tries")
                        await asyncio.sleep(wait)
                        self._lost = asyncio.Event()
                        self._open_gap = (lost_at, self.clock(), last)
                        try:
                            conn = await self._connect()
                            break
                        except QtmError:
                            wait = min(2 * wait, self.backoff_s[1])
                    continue
                if not done:
                    break  # idle: the stream is over
        finally:
            if conn is not None and not self._lost.is_set():
                with contextlib.suppress(Exception):
                    await conn.stream_frames_stop()
                conn.disconnect()

    def stream(self, body: str) -> MocapStream:
        """The samples of one body as a :class:`~coloc_fg.mocap.MocapStream` (capture stamps:
        QTM's clock; arrival: the local clock)."""
        if body not in self.names:
            raise QtmError(f"no 6D body {body!r}; bodies: {', '.join(self.names) or 'none'}")
        b = self.names.index(body)
        poses = np.array([p[b] for p in self.poses]).reshape(-1, 4, 4)
        valid = np.all(np.isfinite(poses), axis=(1, 2))
        n = len(poses)
        return MocapStream(body, np.array(self.qtm_stamps), np.maximum.accumulate(
            np.array(self.arrivals)) if n else np.zeros(0), poses, valid, np.zeros(n, bool),
            np.zeros(n, bool))
