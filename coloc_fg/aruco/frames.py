"""A recording's camera frames as a reference: the reference kind ``aruco_frames``.

A recording names a folder of frames (or a video) and a camera file; every frame is detected
with OpenCV's ``ArucoDetector`` and the camera's pose found from a layout's markers
(:class:`~coloc_fg.aruco.pose.PoseTracker`), giving a
:class:`~coloc_fg.aruco.stream.MarkerStream` of the camera on the headset::

    reference:
      kind: aruco_frames
      path: frames/            # or frames.mp4 with stamps: frames.txt
      options: {camera: cam.yaml, layout: layout.yaml, latency_ms: 60}

Frame stamps (capture instants, on the camera's clock) come from the file names, a number of
seconds (``12.345678.png``) or an integer of 16 or more digits, nanoseconds
(``1403715273262142976.png``, as EuRoC and ROS name them); or from ``stamps``, a text file of
``NAME STAMP_S`` lines for a folder, or of one ``STAMP_S`` per line, in frame order, for a
video. ``camera``, ``layout`` and ``stamps`` relative paths are relative to the folder (or
the video's folder). ``layout`` is a layout file (:func:`~coloc_fg.aruco.markers.read_layout`)
or ``room`` (the default room of :func:`~coloc_fg.aruco.markers.room_layout`).
``map_markers: true`` maps the layout's markers but its anchors from the frames themselves
before the poses are solved (:mod:`coloc_fg.aruco.mapping`; ``wall_sigma_m``: its wall
prior); a map made once from a walk of its own is ``coloc-fg aruco map``'s layout file.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import ConfigError, FormatError
from ..io._text import numbered_rows, parse_floats, read_text
from . import mapping
from .camera import read_camera
from .detect import DetectionLog, detect_markers, make_detector, read_image
from .markers import MarkerLayout, read_layout, room_layout
from .pose import PoseLimits
from .stream import MarkerStream, marker_stream

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm")
_SECONDS = re.compile(r"^[0-9]+(\.[0-9]+)?$")


def _stamp_of(name: str) -> float | None:
    stem = Path(name).stem
    if not _SECONDS.match(stem):
        return None
    return int(stem) * 1e-9 if "." not in stem and len(stem) >= 16 else float(stem)


def _stamps_file(path: Path, with_names: bool) -> list[tuple[str, float]]:
    """``NAME STAMP_S`` rows (``with_names``) or one ``STAMP_S`` per row."""
    what = "NAME STAMP_S" if with_names else "one STAMP_S"
    rows = []
    for line, fields in numbered_rows(path, read_text(path), None):
        if len(fields) != (2 if with_names else 1):
            raise FormatError(path, f"expected {what}, got {' '.join(fields)!r}", line)
        (stamp,) = parse_floats(path, line, fields[-1:], what, first=len(fields))
        rows.append((fields[0] if with_names else "", stamp))
    return rows


def _relative(base: Path, value: str) -> Path:
    p = Path(value)
    return p if p.is_absolute() else base / p


def _frames(path: Path, stamps: str | None):
    """(stamp, image) pairs in file order."""
    import cv2

    if path.is_dir():
        if stamps is not None:
            listed = _stamps_file(_relative(path, stamps), with_names=True)
        else:
            files = sorted(f.name for f in path.iterdir()
                           if f.suffix.lower() in IMAGE_SUFFIXES)
            if not files:
                raise FormatError(path, f"no frames ({', '.join(IMAGE_SUFFIXES)}) in the "
                                  "folder")
            listed = []
            for name in files:
                t = _stamp_of(name)
                if t is None:
                    raise FormatError(path / name, "the name is not a stamp (seconds, or "
                                      "nanoseconds of 16+ digits); give options.stamps")
                listed.append((name, t))
            listed.sort(key=lambda row: row[1])
        for name, t in listed:
            yield t, read_image(path / name)
        return
    if not path.is_file():
        raise FormatError(path, "no such folder of frames or video")
    if stamps is None:
        raise FormatError(path, "a video needs options.stamps (one STAMP_S per frame)")
    listed = _stamps_file(_relative(path.parent, stamps), with_names=False)
    video = cv2.VideoCapture(str(path))
    if not video.isOpened():
        raise FormatError(path, "not a video OpenCV can read")
    try:
        for k, (_, t) in enumerate(listed):
            ok, frame = video.read()
            if not ok:
                raise FormatError(path, f"{k} frames, the stamps file lists {len(listed)}")
            yield t, cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        ok, _ = video.read()
        if ok:
            raise FormatError(path, f"more frames than the {len(listed)} stamps")
    finally:
        video.release()


def images_of(path: str | Path):
    """(name, grey image) of every frame ``path`` holds, in order, stamps or not: an image
    file, a folder of them (sorted by name) or a video (for a map of the markers, where
    the instants do not matter)."""
    import cv2

    p = Path(path)
    if p.is_dir():
        files = sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise FormatError(p, f"no frames ({', '.join(IMAGE_SUFFIXES)}) in the folder")
        for f in files:
            yield str(f), read_image(f)
        return
    if p.suffix.lower() in IMAGE_SUFFIXES:
        yield str(p), read_image(p)
        return
    if not p.is_file():
        raise FormatError(p, "no such image, folder of frames or video")
    video = cv2.VideoCapture(str(p))
    if not video.isOpened():
        raise FormatError(p, "not an image or a video OpenCV can read")
    try:
        k = 0
        while True:
            ok, frame = video.read()
            if not ok:
                break
            yield f"{p}#{k}", cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            k += 1
    finally:
        video.release()
    if k == 0:
        raise FormatError(p, "a video without frames")


def read_aruco_frames(path: str | Path, camera: str, layout: str, stamps: str | None = None,
                      latency_ms: float = 0.0, min_markers: int = 2, map_markers: bool = False,
                      wall_sigma_m: float | None = None) -> MarkerStream:
    """The camera's poses in a recording's frames (module docstring), each arriving
    ``latency_ms`` after its capture (both on the camera's clock); with ``map_markers``, on
    the layout's markers but its anchors as mapped from these very frames
    (:func:`~coloc_fg.aruco.mapping.map_markers`, ``wall_sigma_m`` its wall prior)."""
    p = Path(path)
    base = p if p.is_dir() else p.parent
    cam = read_camera(_relative(base, camera))
    markers: MarkerLayout = room_layout() if layout == "room" \
        else read_layout(_relative(base, layout))
    detector = make_detector(markers.dictionary)
    capture, found = [], []
    last = -np.inf
    for t, image in _frames(p, stamps):
        if not t > last:
            raise FormatError(p, f"frame stamps must rise: {t:.9f} s after {last:.9f} s")
        last = t
        if cam.width is not None and image.shape[::-1] != (cam.width, cam.height):
            raise FormatError(p, f"a frame of {image.shape[1]}x{image.shape[0]} px, the "
                              f"camera's is {cam.width}x{cam.height}")
        capture.append(t)
        found.append(detect_markers(image, detector))
    if not capture:
        raise FormatError(p, "no frames")
    stamps_s = np.array(capture)
    log = DetectionLog.from_images(found)
    if map_markers:
        try:
            markers = mapping.map_markers([(log, cam)], markers,
                                          mapping.MappingParams(wall_sigma_m=wall_sigma_m)
                                          ).layout
        except ConfigError as exc:
            raise FormatError(p, str(exc)) from None
    return marker_stream("camera", stamps_s, stamps_s + latency_ms / 1000.0, log, markers,
                         cam, PoseLimits(min_markers=min_markers))
