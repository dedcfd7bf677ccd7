"""A QTM real-time server that replays recorded trajectories (any reader's output): labs
rehearse without the hardware, and the client's tests run against it.

It speaks what the official SDK needs: the welcome string, ``Version``, ``ByteOrder``,
``GetParameters 6D`` (XML), ``StreamFrames AllFrames|Frequency:n|FrequencyDivisor:n
6D|6DEuler``, ``StreamFrames Stop``, data packets, and NoMoreData after the last frame.

**Streaming as QTM does it.** One replay at a time, broadcast: every client that streams gets
every frame produced while it streams (at its own frequency). The replay starts at the first
``StreamFrames`` and runs to the last frame; a ``StreamFrames`` after that starts a new replay
from the first frame. It is paced in real time times ``speed``; with ``speed`` 0 as fast as the
slowest client reads, and paused while no client streams, so that a dropped client's
successor resumes where it stopped.

**What it is sent cannot stop it.** A malformed command (``Version`` without a number, a
frequency of 0 or ``abc``, bytes that are not UTF-8, a packet that is not a command) is answered
with QTM's error packet; a declared packet size over 64 KiB (or under the header's) is answered
with an error packet and that connection is closed (its stream cannot be resynchronised);
nothing one client sends affects another.

**Faults, for testing a client.** ``drop_after_frames`` closes each connection after sending
that many frames; ``faults`` maps a frame number to what happens once after that frame was
sent: ``drop`` (close every connection), ``malformed`` (send every client a packet of an
unknown type, then close it, as a server gone wrong would), ``stall:S`` (send nothing for S
seconds), ``restart`` (the server goes away and comes back ``restart_s`` later; its replay
starts again from the first frame). :attr:`QtmEmulator.sent` records, per connection, the
frame numbers sent to it, and :attr:`QtmEmulator.injected` the faults as they happened.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field

from ..trajectory import Trajectory
from .qtm_protocol import (
    HEADER,
    MAX_COMMAND_BYTES,
    PACKET_COMMAND,
    PACKET_ERROR,
    PACKET_NO_MORE_DATA,
    PACKET_XML,
    WELCOME,
    QtmError,
    data_packet,
    frames_from_trajectories,
    packet,
    parameters_xml,
    text_packet,
)
from .qtm_rt import QtmSource

UNKNOWN_PACKET_TYPE = 99  #: what ``malformed`` sends: no such packet type exists


@dataclass
class _Stream:
    """One client's request for frames."""

    connection: int
    divisor: int
    euler: bool


@dataclass
class QtmEmulator:
    """Replays ``bodies`` (internal frame, metres) as a QTM real-time server (see above)."""

    bodies: dict[str, Trajectory]
    rate_hz: float | None = None
    speed: float = 1.0  #: 1 real time, 2 twice as fast, 0 as fast as the clients read
    drop_after_frames: int | None = None
    host: str = "127.0.0.1"
    port: int = 22223
    faults: dict[int, str] = field(default_factory=dict)  #: frame number -> fault (above)
    restart_s: float = 0.5  #: how long a ``restart`` keeps the server away [s]
    connections: int = 0  #: connections accepted so far
    #: per connection, the frame numbers sent to it, in order
    sent: dict[int, list[int]] = field(default_factory=dict)
    injected: list[tuple[int, str]] = field(default_factory=list)  #: (frame, fault) done
    _server: asyncio.AbstractServer | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.speed >= 0:
            raise QtmError(f"speed must be >= 0, got {self.speed}")
        if self.rate_hz is not None and not self.rate_hz > 0:
            raise QtmError(f"rate_hz must be > 0, got {self.rate_hz}")
        for frame, fault in self.faults.items():
            kind, _, arg = fault.partition(":")
            if kind not in ("drop", "malformed", "stall", "restart") or (
                    kind == "stall") != bool(arg):
                raise QtmError(f"fault at frame {frame}: {fault!r}; expected drop, malformed, "
                               "stall:SECONDS or restart")
        self.names = list(self.bodies)
        self.stamps, self.poses = frames_from_trajectories(self.bodies, self.rate_hz)
        self.rate = self.rate_hz or next(iter(self.bodies.values())).rate_hz()
        self._streams: dict[asyncio.StreamWriter, _Stream] = {}
        self._writers: set[asyncio.StreamWriter] = set()
        self._streaming = asyncio.Event()
        self._producer: asyncio.Task | None = None
        self._pending_faults = dict(self.faults)
        self._cursor = 0  #: the next frame of the replay (index)

    # --- serving -----------------------------------------------------------------------------

    async def start(self) -> tuple[str, int]:
        self._server = await asyncio.start_server(self._handle, self.host, self.port)
        sock = self._server.sockets[0].getsockname()
        self.host, self.port = sock[0], sock[1]
        return self.host, self.port

    async def close(self) -> None:
        if self._producer is not None:
            self._producer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self._producer
        await self._shut()

    async def serve_forever(self) -> None:
        if self._server is None:
            await self.start()
        while True:  # a ``restart`` replaces the server: serve whichever is current
            await asyncio.sleep(3600)

    async def _shut(self) -> None:
        """Close the listening server and every connection."""
        if self._server is not None:
            self._server.close()
            for writer in list(self._writers):
                writer.close()
            await self._server.wait_closed()
            self._server = None
        self._streams.clear()
        self._streaming.clear()

    # --- one connection ----------------------------------------------------------------------

    async def _handle(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
                      ) -> None:
        self.connections += 1
        connection = self.connections
        self._writers.add(writer)
        writer.write(text_packet(PACKET_COMMAND, WELCOME))
        try:
            while True:
                size, kind = HEADER.unpack(await reader.readexactly(HEADER.size))
                if not HEADER.size <= size <= MAX_COMMAND_BYTES:
                    writer.write(text_packet(PACKET_ERROR, f"Packet size {size} refused: "
                                             f"commands are at most {MAX_COMMAND_BYTES} bytes"))
                    await writer.drain()
                    break  # the stream cannot be resynchronised
                body = await reader.readexactly(size - HEADER.size)
                reply = self._command(body, kind, writer, connection)
                if reply is not None:
                    writer.write(reply)
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError, asyncio.CancelledError):
            pass
        finally:
            self._forget(writer)
            writer.close()

    def _command(self, body: bytes, kind: int, writer: asyncio.StreamWriter,
                 connection: int) -> bytes | None:
        """The answer to one packet (None: no answer)."""
        if kind != PACKET_COMMAND:
            return text_packet(PACKET_ERROR, f"Packet type {kind} unexpected: send commands")
        try:
            text = body.rstrip(b"\0").decode("utf-8")
        except UnicodeDecodeError:
            return text_packet(PACKET_ERROR, "Command is not UTF-8 text")
        words = text.split()
        cmd = words[0].lower() if words else ""
        if cmd == "version":
            return text_packet(PACKET_COMMAND, f"Version set to {words[1]}" if len(words) > 1
                               else "Version is 1.25")
        if cmd == "byteorder":
            return text_packet(PACKET_COMMAND, "Byte order is little endian")
        if cmd == "getparameters":
            return text_packet(PACKET_XML, parameters_xml(self.names))
        if cmd == "streamframes" and len(words) == 2 and words[1].lower() == "stop":
            self._forget(writer)
            return None
        if cmd == "streamframes" and len(words) >= 3:
            divisor = self._divisor(words[1].lower())
            components = {w.lower() for w in words[2:]}
            if divisor is None:
                return text_packet(PACKET_ERROR, f"Invalid frequency: {words[1]}")
            if not components <= {"6d", "6deuler"}:
                return text_packet(PACKET_ERROR, "Unsupported component")
            self._streams[writer] = _Stream(connection, divisor, "6deuler" in components)
            self.sent.setdefault(connection, [])
            self._streaming.set()
            if self._producer is None:
                self._producer = asyncio.create_task(self._produce())
            return None
        return text_packet(PACKET_ERROR, f"Unknown command: {text[:60]}")

    def _divisor(self, rate: str) -> int | None:
        """Frames per frame sent for ``AllFrames``, ``Frequency:n``, ``FrequencyDivisor:n``."""
        kind, _, value = rate.partition(":")
        try:
            if kind == "allframes" and not value:
                return 1
            if kind == "frequency" and float(value) > 0:
                return max(1, int(round(self.rate / float(value))))
            if kind == "frequencydivisor" and int(value) >= 1:
                return int(value)
        except (ValueError, OverflowError):
            pass
        return None

    def _forget(self, writer: asyncio.StreamWriter) -> None:
        self._streams.pop(writer, None)
        self._writers.discard(writer)
        if not self._streams:
            self._streaming.clear()

    # --- the replay ---------------------------------------------------------------------------

    async def _produce(self) -> None:
        """One replay, from the cursor to the last frame, to every stream."""
        try:
            k0, t_start = self._cursor, time.monotonic()
            while self._cursor < len(self.stamps):
                k = self._cursor
                if self.speed == 0:
                    await self._streaming.wait()
                else:
                    delay = t_start + (self.stamps[k] - self.stamps[k0]) / self.speed \
                        - time.monotonic()
                    if delay > 0:
                        await asyncio.sleep(delay)
                await self._broadcast(k)
                self._cursor = k + 1
                fault = self._pending_faults.pop(k + 1, None)
                if fault is not None and await self._inject(k + 1, fault):
                    return  # restarted: the next StreamFrames starts a new replay
                if self.speed == 0 and k % 64 == 0:
                    await asyncio.sleep(0)
            for writer in list(self._streams):
                with contextlib.suppress(ConnectionError, RuntimeError):
                    writer.write(packet(PACKET_NO_MORE_DATA, b""))
                    await writer.drain()
            self._cursor = 0
        finally:
            self._producer = None

    async def _broadcast(self, k: int) -> None:
        cache: dict[bool, bytes] = {}
        for writer, stream in list(self._streams.items()):
            if k % stream.divisor:
                continue
            if stream.euler not in cache:
                cache[stream.euler] = data_packet(k + 1, self.stamps[k], self.poses[k],
                                                  stream.euler)
            try:
                writer.write(cache[stream.euler])
                await writer.drain()
            except (ConnectionError, RuntimeError):
                self._forget(writer)
                continue
            sent = self.sent[stream.connection]
            sent.append(k + 1)
            if self.drop_after_frames and len(sent) >= self.drop_after_frames:
                self._forget(writer)
                writer.close()

    async def _inject(self, frame: int, fault: str) -> bool:
        """Do ``fault`` after ``frame``; True if the server restarted."""
        self.injected.append((frame, fault))
        kind, _, arg = fault.partition(":")
        if kind == "stall":
            await asyncio.sleep(float(arg))
        elif kind in ("drop", "malformed"):
            for writer in list(self._streams):
                if kind == "malformed":
                    with contextlib.suppress(ConnectionError, RuntimeError):
                        writer.write(packet(UNKNOWN_PACKET_TYPE, b"\0\0\0\0"))
                        await writer.drain()
                self._forget(writer)
                writer.close()
        elif kind == "restart":
            await self._shut()
            self._cursor = 0
            await asyncio.sleep(self.restart_s)
            await self.start()
            return True
        return False


def fault_report(emulator: QtmEmulator, source: QtmSource) -> list[str]:
    """What a client (``source``, after its run) got wrong against what ``emulator`` sent and
    injected: every frame sent received exactly once, in order; a gap between every two
    connections, around exactly the frames not sent; a restart reported for each restart; a
    malformed packet recorded for each. Empty if all holds."""
    problems = []
    sent = [emulator.sent[c] for c in sorted(emulator.sent) if emulator.sent[c]]
    expected = [f for frames in sent for f in frames]
    if source.frames != expected:
        first = next((i for i, (a, b) in enumerate(zip(source.frames, expected,
                                                       strict=False)) if a != b),
                     min(len(source.frames), len(expected)))
        problems.append(f"frames differ from those sent from sample {first} on "
                        f"({len(source.frames)} received, {len(expected)} sent)")
    gaps = [(g.last_frame, g.next_frame) for g in source.gaps]
    between = [(a[-1], b[0]) for a, b in zip(sent, sent[1:], strict=False)]
    if gaps != between:
        problems.append(f"gaps {gaps} != between connections {between}")
    restarts = [(r.last_frame, r.first_frame) for r in source.restarts]
    injected = [(f, 1) for f, fault in emulator.injected if fault == "restart"]
    if restarts != injected:
        problems.append(f"restarts {restarts} != injected {injected}")
    malformed = sum(fault == "malformed" for _, fault in emulator.injected)
    if len(source.malformed) != malformed:
        problems.append(f"{len(source.malformed)} malformed packets recorded, {malformed} sent")
    return problems
