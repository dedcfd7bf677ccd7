"""Printed square markers: OpenCV's dictionaries by name, a marker's corners, room layouts.

A marker's frame is OpenCV's: its centre at the origin, x to the right and y up in the printed
image, z out of the paper toward whoever looks at it; its corners, in the order the detector
returns them (top-left, top-right, bottom-right, bottom-left), are at ``(-s/2, s/2, 0)``,
``(s/2, s/2, 0)``, ``(s/2, -s/2, 0)``, ``(-s/2, -s/2, 0)`` for a side ``s`` (the black square).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..errors import ConfigError, FormatError
from ..geometry import FloatArray
from ..io._text import QUATERNION_NORM_TOLERANCE


def dictionary_names() -> list[str]:
    """OpenCV's predefined dictionaries (``DICT_4X4_50``, ..., ``DICT_APRILTAG_36h11``)."""
    import cv2

    return sorted(n for n in dir(cv2.aruco) if n.startswith("DICT_")
                  and isinstance(getattr(cv2.aruco, n), int))


def dictionary(name: str):
    """OpenCV's predefined dictionary ``name`` (a ``cv2.aruco.Dictionary``)."""
    import cv2

    if name not in dictionary_names():
        raise ConfigError(f"unknown ArUco dictionary {name!r}; known: "
                          f"{', '.join(dictionary_names())}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name))


def dictionary_size(name: str) -> int:
    """How many markers dictionary ``name`` holds."""
    return int(dictionary(name).bytesList.shape[0])


def marker_corners(size_m: float) -> FloatArray:
    """(4, 3) a marker's corners in its frame, in the detector's order (module docstring)."""
    h = size_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def facing(position: FloatArray, normal: FloatArray) -> FloatArray:
    """The pose of an upright marker at ``position`` whose face looks along ``normal``
    (horizontal, or straight up for a floor marker, whose image's up is then world +x)."""
    z = np.asarray(normal, float) / np.linalg.norm(normal)
    up = np.array([0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = up - z * (up @ z)
    y /= np.linalg.norm(y)
    return geo.make_pose(np.column_stack([np.cross(y, z), y, z]), position)


@dataclass(frozen=True)
class MarkerLayout:
    """Markers fixed in the room: a dictionary, one size, each marker's id and pose.

    ``anchor`` marks the markers whose poses were measured (they define the room frame); the
    others' poses are where they were meant to be placed.
    """

    dictionary: str = "DICT_4X4_100"
    size_m: float = 0.2  #: side of the black square [m]
    ids: tuple[int, ...] = ()
    world_T_marker: FloatArray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    anchor: tuple[bool, ...] = ()

    def __post_init__(self) -> None:
        poses = np.asarray(self.world_T_marker, float).reshape(-1, 4, 4)
        object.__setattr__(self, "world_T_marker", poses)
        n = len(self.ids)
        if len(poses) != n or len(self.anchor) != n:
            raise ConfigError(f"MarkerLayout: {n} ids, {len(poses)} poses and "
                              f"{len(self.anchor)} anchor flags; expected one each per marker")
        if len(set(self.ids)) != n:
            raise ConfigError(f"MarkerLayout.ids: expected distinct ids, got {list(self.ids)}")
        size = dictionary_size(self.dictionary)
        bad = [i for i in self.ids if not 0 <= i < size]
        if bad:
            raise ConfigError(f"MarkerLayout.ids: {bad} are not in {self.dictionary} (ids "
                              f"0-{size - 1})")
        if not 0.01 <= self.size_m <= 5.0:
            raise ConfigError(f"MarkerLayout.size_m must be in [0.01, 5] m, got {self.size_m}")
        if n and not (np.isfinite(poses).all() and geo.is_rotation(poses[:, :3, :3]).all()):
            raise ConfigError("MarkerLayout.world_T_marker: expected proper rigid transforms")

    def __len__(self) -> int:
        return len(self.ids)

    def index(self) -> dict[int, int]:
        """Marker id to its row in the layout."""
        return {m: i for i, m in enumerate(self.ids)}

    def world_corners(self) -> FloatArray:
        """(M, 4, 3) every marker's corners in the room (made once; read-only)."""
        corners = self.__dict__.get("_world_corners")
        if corners is None:  # asked for every image: kept on the (frozen) layout
            corners = geo.transform_points(self.world_T_marker[:, None],
                                           marker_corners(self.size_m)[None])
            corners.setflags(write=False)
            object.__setattr__(self, "_world_corners", corners)
        return corners


def placed(layout: MarkerLayout, error_m: float, error_deg: float, rng: np.random.Generator,
           wall_m: float = 0.0) -> MarkerLayout:
    """``layout`` as placed by hand: each marker but the anchors off its planned pose by a
    shift in its own plane (sigma ``error_m`` per axis) and a turn about its normal (sigma
    ``error_deg``), as a sheet taped to a wall is, and off the planned plane by sigma
    ``wall_m`` (a wall is flat to a few mm)."""
    free = ~np.asarray(layout.anchor, bool)
    if not free.any() or (error_m == 0 and error_deg == 0 and wall_m == 0):
        return layout
    k = int(free.sum())
    turn = geo.rot_z(rng.normal(0.0, np.radians(error_deg), k))
    shift = np.zeros((k, 3))
    shift[:, :2] = rng.normal(0.0, error_m, (k, 2))
    shift[:, 2] = rng.normal(0.0, wall_m, k)
    poses = layout.world_T_marker.copy()
    poses[free] = poses[free] @ geo.make_pose(turn, shift)
    return MarkerLayout(layout.dictionary, layout.size_m, layout.ids, poses, layout.anchor)


def room_layout(side_m: float = 7.0, spacing_m: float = 1.0,
                heights_m: tuple[float, ...] = (1.2, 2.0), size_m: float = 0.2,
                dictionary_name: str = "DICT_4X4_100") -> MarkerLayout:
    """Markers on the four walls of a square room centred on the origin, every ``spacing_m``
    along each wall at each height, facing in; the lowest marker in the middle of each wall
    is an anchor. The default is the paper's 7 m x 7 m room: 56 markers of 0.2 m."""
    half = side_m / 2.0
    along = np.arange(-half + spacing_m / 2, half, spacing_m)
    if len(along) % 2 == 0:  # a marker in the middle of every wall
        along = np.arange(-half + spacing_m, half - 1e-9, spacing_m)
    poses, anchor = [], []
    for wall in range(4):
        angle = wall * np.pi / 2
        out = np.array([np.cos(angle), np.sin(angle), 0.0])  # the wall's outward normal
        tangent = np.array([-out[1], out[0], 0.0])
        for k, h in enumerate(heights_m):
            for a in along:
                poses.append(facing(out * (half - 0.001) + tangent * a + [0, 0, h], -out))
                anchor.append(k == 0 and abs(a) < 1e-9)
    n = len(poses)
    if n > dictionary_size(dictionary_name):
        raise ConfigError(f"room_layout: {n} markers do not fit in {dictionary_name}")
    return MarkerLayout(dictionary_name, size_m, tuple(range(n)), np.array(poses),
                        tuple(anchor))


def read_layout(path: str | Path) -> MarkerLayout:
    """A layout file: YAML with ``dictionary``, ``size_m`` and ``markers``, a list of ``{id,
    position_m: [x, y, z], quat_xyzw: [x, y, z, w], anchor: true|false}`` (room frame,
    metres; the marker's frame as in the module docstring)."""
    import yaml

    p = Path(path)
    try:
        data = yaml.safe_load(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FormatError(p, "no such layout file") from None
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise FormatError(p, f"not a YAML layout file ({' '.join(str(exc).split())})") from None
    if not isinstance(data, dict) or not isinstance(data.get("markers"), list):
        raise FormatError(p, "expected a mapping with dictionary, size_m and a list markers")
    unknown = set(data) - {"dictionary", "size_m", "markers"}
    if unknown:
        raise FormatError(p, f"unknown key {sorted(unknown)[0]!r} (keys: dictionary, size_m, "
                          "markers)")
    ids, poses, anchor = [], [], []
    for k, m in enumerate(data["markers"]):
        where = f"markers[{k}]"
        if not isinstance(m, dict) or set(m) - {"id", "position_m", "quat_xyzw", "anchor"} \
                or not {"id", "position_m", "quat_xyzw"} <= set(m):
            raise FormatError(p, f"{where}: expected {{id, position_m, quat_xyzw, anchor}}")
        try:
            q = np.asarray(m["quat_xyzw"], float)
            pos = np.asarray(m["position_m"], float)
            if q.shape != (4,) or pos.shape != (3,) or not abs(np.linalg.norm(q) - 1) \
                    <= QUATERNION_NORM_TOLERANCE:
                raise ValueError
            ids.append(int(m["id"]))
        except (TypeError, ValueError):
            raise FormatError(p, f"{where}: expected an integer id, position_m of 3 numbers "
                              "and a unit quat_xyzw of 4") from None
        poses.append(geo.from_pos_quat_xyzw(pos, q / np.linalg.norm(q)))
        anchor.append(bool(m.get("anchor", False)))
    try:
        return MarkerLayout(str(data.get("dictionary", "DICT_4X4_100")),
                            float(data.get("size_m", 0.2)), tuple(ids),
                            np.array(poses).reshape(-1, 4, 4), tuple(anchor))
    except (ConfigError, TypeError, ValueError) as exc:
        raise FormatError(p, str(exc)) from None


def write_layout(path: str | Path, layout: MarkerLayout) -> None:
    """Write ``layout`` as :func:`read_layout` reads it."""
    import yaml

    pos, quat = geo.to_pos_quat_xyzw(layout.world_T_marker)
    markers = [{"id": int(i), "position_m": [round(float(v), 6) for v in p],
                "quat_xyzw": [round(float(v), 9) for v in q], "anchor": bool(a)}
               for i, p, q, a in zip(layout.ids, pos, quat, layout.anchor, strict=True)]
    Path(path).write_text(yaml.safe_dump({"dictionary": layout.dictionary,
                                          "size_m": layout.size_m, "markers": markers},
                                         sort_keys=False), encoding="utf-8")
