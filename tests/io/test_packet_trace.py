"""Packet traces: written and read back, recorded from real UDP packets on this machine's
loopback and rendered, and refused with the line when malformed."""

import json
import socket
import threading
import time

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.cli import main
from coloc_fg.clock_sync import PingLog, estimate_clock
from coloc_fg.errors import FormatError
from coloc_fg.io.packet_trace import read_packet_trace, write_packet_trace
from coloc_fg.sharing import PacketLog, RenderMethod, SharingSpec, render

SENDER_OFFSET_S = 1000.0  # the sender's clock runs this far ahead of the receiver's
V = np.array([1.0, 0.5, 0.0])  # m/s


def _poses(sender_t: float) -> np.ndarray:
    head = geo.pose_from_xyz_yaw([V * sender_t + [0.0, 0.0, 1.7]], [0.0])[0]
    return np.stack([head, head @ geo.make_pose(np.eye(3), [0.3, 0.2, -0.4])])


def _record(n: int = 90, rate_hz: float = 30.0) -> tuple[PacketLog, PingLog]:
    """A sender thread sends ``n`` pose packets (JSON over UDP) and answers pings; the
    receiver records each packet's arrival on its own clock and pings once every 10."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    done = threading.Event()

    def sender() -> None:
        due = time.monotonic()
        for _ in range(n):
            while (wait := due - time.monotonic()) > 0:  # answer pings as they come
                tx.settimeout(wait)
                try:
                    data, addr = tx.recvfrom(4096)
                except TimeoutError:
                    break
                t2 = time.monotonic() + SENDER_OFFSET_S
                tx.sendto(json.dumps({"pong": json.loads(data)["t1"], "t2": t2, "t3": (
                    time.monotonic() + SENDER_OFFSET_S)}).encode(), addr)
            t = time.monotonic() + SENDER_OFFSET_S
            tx.sendto(json.dumps({"capture": t, "poses": _poses(t).tolist(),
                                  "velocity": [[*V, 0, 0, 0]] * 2}).encode(),
                      rx.getsockname())
            due += 1.0 / rate_hz
        done.set()

    thread = threading.Thread(target=sender)
    thread.start()
    packets, pings = [], []
    while not (done.is_set() and len(packets) >= n):
        try:
            data = rx.recv(65536)
        except TimeoutError:
            break
        arrival = time.monotonic()
        msg = json.loads(data)
        if "pong" in msg:
            pings.append((msg["pong"], msg["t2"], msg["t3"], arrival))
            continue
        packets.append((arrival, msg["capture"], msg["poses"], msg["velocity"]))
        if len(packets) % 10 == 1:
            rx.sendto(json.dumps({"t1": time.monotonic()}).encode(), tx.getsockname())
    thread.join()
    rx.close()
    tx.close()
    a, c, p, v = zip(*packets, strict=True)
    return (PacketLog(np.array(a), np.array(c), np.array(p), np.array(v, dtype=float),
                      ("head", "right_hand")), PingLog(*np.array(pings).T))


def test_a_trace_reads_back_to_the_same_values(tmp_path):
    log, pings = _record(40)
    velocity = log.velocity.copy()
    velocity[::3] = np.nan
    log = PacketLog(log.arrival_s, log.capture_s, log.poses, velocity, log.bodies)
    write_packet_trace(tmp_path / "trace", {"user2": log}, {"user2": pings})
    packets, pings_back = read_packet_trace(tmp_path / "trace")
    back = packets["user2"]
    assert back.bodies == ("head", "right_hand")
    for name in ("arrival_s", "capture_s", "poses", "velocity"):
        np.testing.assert_allclose(getattr(back, name), getattr(log, name), atol=1e-15)
    np.testing.assert_array_equal(pings_back["user2"].t4_s, pings.t4_s)


def test_real_packets_over_loopback_are_rendered_where_the_sender_is_now(tmp_path):
    log, pings = _record()
    write_packet_trace(tmp_path / "trace", {"user2": log}, {"user2": pings})
    packets, pings = read_packet_trace(tmp_path / "trace")
    log = packets["user2"]
    clock = estimate_clock(pings["user2"], log.capture_s, log.arrival_s)
    # render between arrivals: the newest packet is then ~17 ms old at 30 Hz (~2 cm at
    # 1.1 m/s); prediction, with the clocks synchronised by the pings, is not behind
    frames = log.arrival_s[10:] + 0.017
    truth = np.stack([_poses(t + SENDER_OFFSET_S) for t in frames])
    err = {m: np.linalg.norm(render(log, clock, frames, m, SharingSpec())[:, :, :3, 3]
                             - truth[:, :, :3, 3], axis=-1) for m in RenderMethod}
    assert np.median(err[RenderMethod.NEWEST]) > 0.01
    for m in (RenderMethod.EXTRAPOLATE, RenderMethod.KALMAN):
        assert np.median(err[m]) < 0.002, m  # the loopback's timing noise, a few ms at most
    out = tmp_path / "rendered.csv"
    assert main(["remote", str(tmp_path / "trace"), "--method", "kalman", "--out",
                 str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "sender,t_s,body,x,y,z,qx,qy,qz,qw"
    assert len(lines) > 100 and lines[1].startswith("user2,")
    assert main(["remote", str(tmp_path / "trace"), "--out", str(out)]) == 2  # kept


@pytest.mark.parametrize("text, message", [
    ("sender,arrival_s\n", "packets.csv:1: expected the header sender,arrival_s,capture_s"),
    ("HEADER\nu,1.0,2.0,head,0,0,0,0,0,0,1,,,,,,\nu,1.5,x,head,0,0,0,0,0,0,1,,,,,,\n",
     r"packets.csv:3: field 3 \('x'\) is not a number"),
    ("HEADER\nu,1.0,2.0,head,0,0,0,0,0,0,2,,,,,,\n", "packets.csv:2: quaternion norm"),
    ("HEADER\nu,1.0,2.0,head,0,0,0,0,0,0,1,,,,,,\nu,1.0,2.0,hand,0,0,0,0,0,0,1,,,,,,\n"
     "u,1.1,2.1,head,0,0,0,0,0,0,1,,,,,,\n",
     r"packets.csv:4: a packet of 'u' has bodies \['head'\]; its first had \['head', 'hand'\]"),
    ("HEADER\nu,1.0,2.0,head,0,0,0,0,0,0,1,1,2,,,,\n",
     r"packets.csv:2: field 14 \(''\) is not a number; expected a velocity"),
])
def test_malformed_traces_name_the_line(tmp_path, text, message):
    header = "sender,arrival_s,capture_s,body,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz"
    (tmp_path / "packets.csv").write_text(text.replace("HEADER", header))
    with pytest.raises(FormatError, match=message):
        read_packet_trace(tmp_path)


def test_pings_are_checked_too(tmp_path):
    (tmp_path / "packets.csv").write_text(
        "sender,arrival_s,capture_s,body,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz\n"
        "u,1.0,2.0,head,0,0,0,0,0,0,1,,,,,,\n")
    (tmp_path / "pings.csv").write_text("sender,t1_s,t2_s,t3_s,t4_s\nu,1.0,5.0,5.0,0.5\n")
    with pytest.raises(FormatError, match="pings.csv:2: a reply cannot come back"):
        read_packet_trace(tmp_path)
    (tmp_path / "pings.csv").write_text("sender,t1_s,t2_s,t3_s,t4_s\nv,1.0,5.0,5.0,1.5\n")
    with pytest.raises(FormatError, match=r"pings of \['v'\], who sent no packets"):
        read_packet_trace(tmp_path)
    with pytest.raises(FormatError, match="expected a trace folder"):
        read_packet_trace(tmp_path / "packets.csv")
