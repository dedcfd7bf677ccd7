"""ROS 1 and ROS 2 bags, through the ``rosbags`` library (pure Python, no ROS install).

``rosbag:/topic`` reads one topic of type geometry_msgs/PoseStamped,
geometry_msgs/TransformStamped or nav_msgs/Odometry; ``rosbag:/tf#child`` reads the transforms
of a tf2_msgs/TFMessage topic whose child frame is ``child``. Stamps are the messages' header
stamps (``stamp="bag"``: the time the bag recorded them). ROS frames are right-handed, Z up,
metres, as the internal ones: no conversion.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import FormatError
from ..trajectory import Trajectory
from ._text import check_values

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped",
              "nav_msgs/msg/Odometry", "tf2_msgs/msg/TFMessage")


def _stamp(header) -> float:
    sec = header.stamp.sec
    nsec = getattr(header.stamp, "nanosec", None)
    if nsec is None:
        nsec = header.stamp.nsec
    return sec + nsec * 1e-9


def read_rosbag(path: str | Path, selector: str | None = None, stamp: str = "header",
                normalize: bool = False, up: str = "z") -> Trajectory:
    """Poses of one topic (see the module docstring); ``up`` is the up axis of the poses'
    frame (``z``, ROS's convention, by default; ``y`` for a mocap node that publishes in
    Motive's or QTM's Y-up frame, ``-y``), converted to internal Z-up."""
    from rosbags.highlevel import AnyReader

    if not selector:
        raise FormatError(path, "no topic given; use rosbag:/topic (or rosbag:/tf#child)")
    if stamp not in ("header", "bag"):
        raise FormatError(path, f"stamp must be 'header' or 'bag', got {stamp!r}")
    if up not in geo.UP_AXES:
        raise FormatError(path, f"up must be one of {', '.join(geo.UP_AXES)}, got {up!r}")
    topic, _, child = selector.partition("#")
    p = Path(path)
    if not p.exists():
        raise FormatError(p, "no such file")
    try:
        reader = AnyReader([p])
        reader.open()
    except Exception as exc:  # rosbags raises its own types for broken bags
        raise FormatError(p, f"not a readable ROS bag ({type(exc).__name__}: {exc})") from None
    try:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:
            topics = sorted({f"{c.topic} ({c.msgtype})" for c in reader.connections})
            raise FormatError(p, f"no topic {topic!r}; topics: {', '.join(topics) or 'none'}")
        msgtype = conns[0].msgtype
        if msgtype not in POSE_TYPES:
            raise FormatError(p, f"topic {topic} has type {msgtype}; expected one of "
                              f"{', '.join(POSE_TYPES)}")
        if msgtype == "tf2_msgs/msg/TFMessage" and not child:
            raise FormatError(p, f"topic {topic} is tf: choose a child frame as {topic}#CHILD")
        stamps, rows, parent = [], [], None
        try:
            for conn, bag_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                items = []
                if msgtype == "geometry_msgs/msg/PoseStamped":
                    items = [(msg.header, msg.pose.position, msg.pose.orientation)]
                elif msgtype == "nav_msgs/msg/Odometry":
                    items = [(msg.header, msg.pose.pose.position, msg.pose.pose.orientation)]
                elif msgtype == "geometry_msgs/msg/TransformStamped":
                    items = [(msg.header, msg.transform.translation, msg.transform.rotation)]
                else:
                    items = [(tf.header, tf.transform.translation, tf.transform.rotation)
                             for tf in msg.transforms if tf.child_frame_id == child]
                for header, pos, q in items:
                    parent = parent or header.frame_id or "ros"
                    stamps.append(_stamp(header) if stamp == "header" else bag_ns * 1e-9)
                    rows.append([pos.x, pos.y, pos.z, q.x, q.y, q.z, q.w])
        except FormatError:
            raise
        except Exception as exc:
            raise FormatError(p, f"message on {topic} cannot be decoded ({type(exc).__name__}: "
                              f"{exc})") from None
    finally:
        reader.close()
    if not rows:
        what = f"no transform with child frame {child!r}" if child else "no messages"
        raise FormatError(p, f"topic {topic}: {what}")
    data = np.array(rows, dtype=float)
    check_values(p, None, np.array(stamps), data[:, :3], data[:, 3:], normalize,
                 what=f"topic {topic}:", unit="message")
    order = np.argsort(np.array(stamps), kind="stable")
    traj = Trajectory.from_pos_quat_xyzw(np.array(stamps)[order], data[order, :3],
                                         data[order, 3:], parent or "ros",
                                         child or topic.strip("/").replace("/", "_"))
    return traj if up == "z" else traj.replace(poses=geo.up_axis_to_internal(traj.poses, up))
