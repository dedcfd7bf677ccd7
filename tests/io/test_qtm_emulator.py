"""The QTM emulator behaves as a QTM server does: every client gets every frame, malformed
input is answered and never stops it, and injected faults are what a client sees."""

import asyncio
import logging
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coloc_fg.io.qtm_emulator import QtmEmulator, fault_report
from coloc_fg.io.qtm_protocol import HEADER, PACKET_COMMAND, PACKET_ERROR, QtmError
from coloc_fg.io.qtm_rt import QtmSource

from ..conftest import random_trajectory

pytest.importorskip("qtm_rt")


def _bodies(n=400):
    return {"Head": random_trajectory(1, n=n, child="Head")}


async def _exchange(port: int, raw: bytes, replies: int = 1) -> list[tuple[int, bytes]]:
    """Send raw bytes on a fresh connection; the packets answered (after the welcome)."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    out = []
    try:
        writer.write(raw)
        await writer.drain()
        for _ in range(replies + 1):
            head = await asyncio.wait_for(reader.readexactly(HEADER.size), 5)
            size, kind = HEADER.unpack(head)
            out.append((kind, await reader.readexactly(size - HEADER.size)))
    except asyncio.IncompleteReadError:
        pass
    finally:
        writer.close()
    return out[1:]


def _command(text: bytes) -> bytes:
    return struct.pack("<II", HEADER.size + len(text) + 1, PACKET_COMMAND) + text + b"\0"


def test_two_clients_each_receive_every_frame():
    async def go():
        emu = QtmEmulator(_bodies(), speed=0, port=0)
        host, port = await emu.start()
        a, b = QtmSource(host, port), QtmSource(host, port)
        await asyncio.gather(a.run(idle_timeout_s=1.0), b.run(idle_timeout_s=1.0))
        await emu.close()
        return a, b

    a, b = asyncio.run(go())
    assert a.frames == b.frames == list(range(1, 401))


def test_a_client_after_a_replay_gets_a_new_replay():
    async def go():
        emu = QtmEmulator(_bodies(100), speed=0, port=0)
        host, port = await emu.start()
        first = QtmSource(host, port)
        await first.run(idle_timeout_s=0.5)
        later = QtmSource(host, port)
        await later.run(idle_timeout_s=0.5)
        await emu.close()
        return first, later

    first, later = asyncio.run(go())
    assert first.frames == later.frames == list(range(1, 101))


@pytest.mark.parametrize(("raw", "answer"), [
    (_command(b"Version"), (PACKET_COMMAND, b"Version is 1.25\0")),
    (_command(b"StreamFrames Frequency:0 6D"), (PACKET_ERROR, b"Invalid frequency: Frequency:0\0")),
    (_command(b"StreamFrames Frequency:abc 6D"), (PACKET_ERROR,
                                                  b"Invalid frequency: Frequency:abc\0")),
    (_command(b"StreamFrames AllFrames 3D"), (PACKET_ERROR, b"Unsupported component\0")),
    (_command(b"\xff\xfe\xfd"), (PACKET_ERROR, b"Command is not UTF-8 text\0")),
    (struct.pack("<II", 12, 3) + b"abcd", (PACKET_ERROR,
                                           b"Packet type 3 unexpected: send commands\0")),
    (struct.pack("<II", 0xFFFFFFF0, 1), (PACKET_ERROR, b"Packet size 4294967280 refused: "
                                         b"commands are at most 65536 bytes\0")),
    (struct.pack("<II", 3, 1), (PACKET_ERROR, b"Packet size 3 refused: commands are at most "
                                b"65536 bytes\0")),
])
def test_malformed_input_is_answered_and_others_are_served(raw, answer, caplog):
    async def go():
        emu = QtmEmulator(_bodies(200), speed=0, port=0)
        host, port = await emu.start()
        replies = await _exchange(port, raw)
        good = QtmSource(host, port)
        await good.run(idle_timeout_s=0.5)
        await emu.close()
        return replies, good

    with caplog.at_level(logging.ERROR, logger="asyncio"):
        replies, good = asyncio.run(go())
    assert replies[0] == answer
    assert good.frames == list(range(1, 201))
    assert not [r for r in caplog.records if r.levelno >= logging.ERROR]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.binary(max_size=40), st.builds(
    _command, st.text(max_size=40).map(lambda t: t.encode("utf-8", "surrogatepass")))),
    max_size=4))
def test_fuzzed_packets_never_stop_the_server(chunks):
    """Random packets and byte soup from one client; a well-behaved client is still served
    every frame."""
    async def go():
        emu = QtmEmulator(_bodies(60), speed=0, port=0)
        host, port = await emu.start()
        reader, writer = await asyncio.open_connection(host, port)
        for chunk in chunks:
            writer.write(chunk)
        await writer.drain()
        good = QtmSource(host, port)
        await good.run(max_frames=60, idle_timeout_s=0.3)  # ends idle only if frames are lost
        writer.close()
        await emu.close()
        return good

    assert asyncio.run(go()).frames == list(range(1, 61))


def test_fault_names_are_checked():
    with pytest.raises(QtmError, match="expected drop, malformed, stall:SECONDS or restart"):
        QtmEmulator(_bodies(10), faults={3: "explode"})
    with pytest.raises(QtmError, match="speed must be >= 0"):
        QtmEmulator(_bodies(10), speed=-1)


def test_a_restarted_server_starts_a_new_segment():
    """After a restart the frames start again from 1: reported, a new segment, and the
    newest segment's stream is a valid one (stamps sorted)."""
    async def go():
        emu = QtmEmulator(_bodies(300), speed=0, port=0, faults={120: "restart"},
                          restart_s=0.2)
        host, port = await emu.start()
        src = QtmSource(host, port)
        await src.run(idle_timeout_s=1.0)
        await emu.close()
        return src

    src = asyncio.run(go())
    assert len(src.restarts) == 1 and src.restarts[0].last_frame == 120
    assert src.restarts[0].first_frame == 1
    assert src.frames == list(range(1, 121)) + list(range(1, 301))
    old, new = src.streams("Head")
    assert len(old) == 120 and len(new) == 300
    assert src.stream("Head").trajectory().stamps[0] == pytest.approx(0.0)


def test_reconnect_tries_are_counted_per_outage():
    """39 brief drops, each recovered at the first try: the client does not give up, though
    it may try only twice per outage. (395 frames: a drop after the last frame would start
    a new replay for the client that reconnects, as for any client asking after the end.)"""
    async def go():
        emu = QtmEmulator(_bodies(395), speed=0, port=0, drop_after_frames=10)
        host, port = await emu.start()
        src = QtmSource(host, port)
        await src.run(idle_timeout_s=1.0, max_reconnects=2)
        await emu.close()
        return src

    src = asyncio.run(go())
    assert src.frames == list(range(1, 396)) and len(src.gaps) == 39


def test_a_server_that_stays_down_is_a_clear_error():
    async def go():
        emu = QtmEmulator(_bodies(2000), speed=1.0, port=0)
        host, port = await emu.start()
        src = QtmSource(host, port, backoff_s=(0.02, 0.05))

        async def kill():
            await asyncio.sleep(0.3)
            await emu.close()

        await asyncio.gather(src.run(idle_timeout_s=2.0, max_reconnects=5), kill())

    with pytest.raises(QtmError, match="could not reconnect after 5 tries"):
        asyncio.run(go())


def _fault_run(n_frames: int, faults: dict[int, str], speed: float, seed: int = 0):
    bodies = {"Head": random_trajectory(seed, n=n_frames, child="Head")}

    async def go():
        emu = QtmEmulator(bodies, speed=speed, port=0, faults=faults, restart_s=0.3)
        host, port = await emu.start()
        src = QtmSource(host, port, backoff_s=(0.02, 0.2))
        await src.run(idle_timeout_s=2.0)
        await emu.close()
        return emu, src

    return asyncio.run(go())


def check_fault_run(emu: QtmEmulator, src: QtmSource, faults: dict[int, str]) -> None:
    assert emu.injected == sorted(faults.items())
    assert fault_report(emu, src) == []
    for stream in src.streams("Head"):
        assert np.all(np.diff(stream.capture_stamps) > 0)


def test_the_fault_report_finds_what_a_client_got_wrong():
    emu, src = _fault_run(300, {100: "drop"}, speed=0.0)
    assert fault_report(emu, src) == []
    src.frames.pop(150)
    src.gaps.clear()
    problems = fault_report(emu, src)
    assert len(problems) == 2 and "from sample 150 on" in problems[0]


def test_fault_run_at_full_speed():
    """Drops, a stall, a malformed packet and a restart during a 60 s recording streamed as
    fast as the client reads: no frame is lost (the replay waits for the client)."""
    rng = np.random.default_rng(7)
    at = sorted(rng.choice(np.arange(200, 5800), 5, replace=False).tolist())
    faults = dict(zip(at, ["drop", "stall:0.5", "malformed", "restart", "drop"], strict=True))
    emu, src = _fault_run(6000, faults, speed=0.0)
    check_fault_run(emu, src, faults)
    assert len(src.gaps) == 4  # two drops, the malformed packet, the restart


def test_fault_run_in_real_time_loses_only_what_was_not_sent():
    """At 10 x real time, frames produced while the client reconnects are lost: exactly those
    between the gap's last and next frame."""
    faults = {300: "drop", 700: "malformed"}
    emu, src = _fault_run(1200, faults, speed=10.0)
    check_fault_run(emu, src, faults)
    assert any(g.next_frame > g.last_frame + 1 for g in src.gaps)
