"""What the QTM real-time protocol 1.25 (little-endian TCP, port 22223) looks like on the
wire, as far as the emulator and the client use it: packet framing, the 6D data packet, the
``GetParameters 6D`` XML, and the recording's frames on a common grid.

Units and axes: QTM sends millimetres in its own axes (Z up by default, as the internal frame);
6D rotation matrices are 9 floats column by column; 6D Euler angles are degrees, intrinsic
X-Y-Z (QTM's default roll, pitch, yaw definition). A body not tracked in a frame is NaN.
"""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import ColocError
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
MAX_COMMAND_BYTES = 65536  #: a command packet longer than this is refused, not awaited


class QtmError(ColocError):
    """The QTM link failed (no server, no such body, a protocol error)."""


def packet(kind: int, payload: bytes) -> bytes:
    return HEADER.pack(HEADER.size + len(payload), kind) + payload


def text_packet(kind: int, text: str) -> bytes:
    return packet(kind, text.encode() + b"\0")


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


def parameters_xml(names: list[str]) -> str:
    """The answer to ``GetParameters 6D``: the bodies' names and the Euler convention."""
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


def data_packet(frame_number: int, stamp_s: float, poses: np.ndarray, euler: bool = False
                ) -> bytes:
    """The data packet of one frame: QTM timestamp [us], frame number, the bodies' poses
    (B, 4, 4) as 6D (position + rotation matrix) or 6D Euler components."""
    body = [BODIES.pack(len(poses), 0, 0)]
    for pose in poses:
        pos = pose[:3, 3] * 1000.0
        if euler:
            ang = (Rotation.from_matrix(pose[:3, :3]).as_euler(EULER_ORDER, degrees=True)
                   if np.all(np.isfinite(pose)) else np.full(3, np.nan))
            body.append(POS.pack(*pos) + EULER.pack(*ang))
        else:
            body.append(POS.pack(*pos) + ROT.pack(*pose[:3, :3].ravel(order="F")))
    comp = b"".join(body)
    ctype = COMPONENT_6D_EULER if euler else COMPONENT_6D
    payload = DATA.pack(int(round(stamp_s * 1e6)), frame_number, 1) \
        + COMPONENT.pack(COMPONENT.size + len(comp), ctype) + comp
    return packet(PACKET_DATA, payload)
