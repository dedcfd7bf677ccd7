"""``coloc-fg aruco detect|calibrate-camera|print|map``: printed markers and real photos of
them."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from .. import geometry as geo
from ..aruco.camera import read_camera, write_camera
from ..aruco.charuco import board_size, calibrate_camera, make_board
from ..aruco.detect import DetectionLog, detect_markers, make_detector, marker_poses, read_image
from ..aruco.frames import images_of
from ..aruco.mapping import MappingParams, map_markers
from ..aruco.markers import read_layout, room_layout, write_layout
from ..aruco.printing import parse_ids, print_markers
from ..errors import ConfigError


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a length in metres, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a length > 0 m, got {text!r}")
    return value


def _images_and_dictionary(p: argparse.ArgumentParser) -> None:
    p.add_argument("images", nargs="+", metavar="IMAGE")
    p.add_argument("--dictionary", required=True, help="OpenCV's name, e.g. DICT_6X6_250")


def _add_detect(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "detect", help="find markers in images (ids, corners; poses with a camera and size)",
        description="Run OpenCV's ArUco detector (sub-pixel corners) on each image and print "
        "the ids and corners [px] of the markers found; with --camera and --marker-m, also "
        "each marker's pose in the camera frame (x right, y down, z forward; both planar "
        "solutions are computed, the better one is printed with its ambiguity: the ratio of "
        "the two reprojection errors, near 1 when the flip cannot be told apart).")
    _images_and_dictionary(p)
    p.add_argument("--camera", type=Path, help="camera file (OpenCV FileStorage YAML)")
    p.add_argument("--marker-m", type=_positive, help="side of the black square [m]")
    p.add_argument("--json", action="store_true", help="one JSON object per image")
    p.set_defaults(func=_cmd_detect)


def _cmd_detect(args: argparse.Namespace) -> int:
    if (args.camera is None) != (args.marker_m is None):
        raise ConfigError("--camera and --marker-m go together (a pose needs both)")
    camera = read_camera(args.camera) if args.camera is not None else None
    detector = make_detector(args.dictionary)
    for path in args.images:
        image = read_image(path)
        det = detect_markers(image, detector)
        poses = marker_poses(det, camera, args.marker_m) if camera is not None else None
        markers = []
        for k, marker_id in enumerate(det.ids):
            m = {"id": int(marker_id), "corners_px": det.corners[k].round(3).tolist()}
            if poses is not None:
                mp = poses[k]
                pose = mp.camera_T_marker[0]
                m["camera_T_marker"] = pose.round(6).tolist()
                m["reprojection_px"] = round(float(mp.reprojection_px[0]), 4)
                m["ambiguity"] = round(mp.ambiguity, 4)
            markers.append(m)
        if args.json:
            print(json.dumps({"image": path, "width": image.shape[1],
                              "height": image.shape[0], "markers": markers}))
            continue
        print(f"{path}: {len(markers)} marker(s)")
        for m in markers:
            line = f"  id {m['id']:4d}  corners " + " ".join(
                f"({x:.1f},{y:.1f})" for x, y in m["corners_px"])
            if "camera_T_marker" in m:
                x, y, z = (row[3] for row in m["camera_T_marker"][:3])
                line += (f"  at ({x:+.3f}, {y:+.3f}, {z:+.3f}) m, reprojection "
                         f"{m['reprojection_px']:.2f} px, ambiguity {m['ambiguity']:.2f}")
            print(line)
    return 0


def _add_calibrate_camera(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate-camera", help="camera intrinsics from photos of a ChArUco board",
        description="Detect a ChArUco board in each photo (OpenCV's CharucoDetector), "
        "interpolate its chessboard corners and calibrate the camera (cv2.calibrateCamera); "
        "write the camera as OpenCV FileStorage YAML. With fewer than three usable views the "
        "principal point stays at the image centre and k3 and the tangential terms at 0.")
    _images_and_dictionary(p)
    p.add_argument("--charuco", required=True, metavar="COLSxROWS",
                   help="the board's squares, as cv2.aruco.CharucoBoard((cols, rows)) counts")
    p.add_argument("--square-m", required=True, type=_positive, help="square side [m]")
    p.add_argument("--marker-m", required=True, type=_positive, help="marker side [m]")
    p.add_argument("--out", required=True, type=Path, metavar="CAM.yaml")
    p.set_defaults(func=_cmd_calibrate_camera)


def _cmd_calibrate_camera(args: argparse.Namespace) -> int:
    cols, rows = board_size(args.charuco)
    board = make_board(cols, rows, args.square_m, args.marker_m, args.dictionary)
    cal = calibrate_camera(args.images, board)
    write_camera(args.out, cal.camera, cal.avg_reprojection_error)
    k = cal.camera.camera_matrix
    print(f"{len(cal.views_used)} view(s) used, {len(cal.views_skipped)} skipped"
          + (f" ({', '.join(cal.views_skipped)})" if cal.views_skipped else ""))
    print(f"fx {k[0, 0]:.2f} fy {k[1, 1]:.2f} cx {k[0, 2]:.2f} cy {k[1, 2]:.2f} px, "
          f"distortion {' '.join(f'{v:+.4f}' for v in cal.camera.distortion)}, "
          f"RMS reprojection {cal.avg_reprojection_error:.3f} px")
    print(f"wrote {args.out}")
    return 0


def _add_print(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "print", help="printable markers at true size (PDF or PNG)",
        description="Write markers at true size on A4 pages, each with its id and dictionary "
        "under it. Print at 100 %% (no fit to page); PNG pages are 300 dpi.")
    p.add_argument("--dictionary", required=True, help="OpenCV's name, e.g. DICT_4X4_50")
    p.add_argument("--ids", required=True, help="ids and ranges, e.g. 0-7 or 1,3,10-12")
    p.add_argument("--size-m", required=True, type=_positive,
                   help="side of the black square [m]")
    p.add_argument("--out", required=True, type=Path, help="markers.pdf or markers.png")
    p.set_defaults(func=_cmd_print)


def _cmd_print(args: argparse.Namespace) -> int:
    ids = parse_ids(args.ids, args.dictionary)
    for path in print_markers(args.dictionary, ids, args.size_m, args.out):
        print(f"wrote {path}")
    return 0


def _add_map(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "map", help="map hand-placed markers from frames of a walk around the room",
        description="Detect the layout's markers in every frame (images, folders of them, "
        "videos), map the markers that are not anchors (a bundle adjustment: every frame's "
        "camera and every marker's corners; the anchors held, each marker's corners held to "
        "its printed square) and write the layout with their mapped poses. A marker seen in "
        "fewer than --min-images frames keeps its pose from the layout.")
    p.add_argument("frames", nargs="+", metavar="FRAMES",
                   help="image files, folders of frames or videos, in any order")
    p.add_argument("--camera", required=True, type=Path,
                   help="camera file (OpenCV FileStorage YAML)")
    p.add_argument("--layout", required=True,
                   help="the planned layout file (anchors marked), or 'room'")
    p.add_argument("--out", required=True, type=Path, metavar="MAPPED.yaml",
                   help="the mapped layout file (not the planned one)")
    p.add_argument("--wall-sigma-m", type=_positive,
                   help="how far a marker may be off the plane of its planned pose (a flat "
                   "wall) [m]; default: no such prior")
    p.add_argument("--min-images", type=int, default=MappingParams.min_images,
                   help="frames a marker must be seen in to be mapped (default %(default)s)")
    p.add_argument("--json", action="store_true", help="the report as one JSON object")
    p.set_defaults(func=_cmd_map)


def _cmd_map(args: argparse.Namespace) -> int:
    planned = room_layout() if args.layout == "room" else read_layout(args.layout)
    if args.layout != "room" and args.out.resolve() == Path(args.layout).resolve():
        raise ConfigError(f"--out {args.out} is the planned layout; write the map elsewhere")
    camera = read_camera(args.camera)
    params = MappingParams(wall_sigma_m=args.wall_sigma_m, min_images=args.min_images)
    detector = make_detector(planned.dictionary)
    found = [detect_markers(image, detector) for path in args.frames
             for _, image in images_of(path)]
    result = map_markers([(DetectionLog.from_images(found), camera)], planned, params)
    write_layout(args.out, result.layout)
    report = _map_report(planned, result, len(found))
    if args.json:
        print(json.dumps(report))
        return 0
    rare = [m["id"] for m in report["markers"] if not m["anchor"] and not m["mapped"]]
    print(f"{len(found)} frame(s), {result.images_used} with two markers of the layout or more;"
          f" {int(result.mapped.sum())} of {len(planned)} markers mapped "
          f"({sum(planned.anchor)} anchors held"
          + (f"; seen too rarely, kept as planned: {rare}" if rare else "")
          + f"), RMS reprojection {result.reprojection_px:.3f} px")
    for m in report["markers"]:
        if m["mapped"]:
            print(f"  id {m['id']:4d}  moved {m['moved_mm']:6.1f} mm, turned "
                  f"{m['turned_deg']:5.2f} deg from the layout; sigma {m['sigma_mm']:.1f} mm "
                  f"(seen in {m['images']} frames)")
    print(f"wrote {args.out}")
    return 0


def _map_report(planned, result, frames: int) -> dict:
    """What ``coloc-fg aruco map`` prints: per marker, how far the map moved it."""
    markers = []
    for row, marker_id in enumerate(planned.ids):
        miss = geo.inverse(planned.world_T_marker[row]) @ result.layout.world_T_marker[row]
        m = {"id": int(marker_id), "anchor": bool(planned.anchor[row]),
             "mapped": bool(result.mapped[row]), "images": int(result.images[row])}
        if m["mapped"]:
            m |= {"moved_mm": round(1000 * float(np.linalg.norm(miss[:3, 3])), 3),
                  "turned_deg": round(float(np.degrees(geo.rotation_angle(miss))), 4),
                  "sigma_mm": round(1000 * float(result.position_sigma_m[row]), 3)}
        markers.append(m)
    return {"frames": frames, "used": result.images_used,
            "reprojection_px": round(result.reprojection_px, 4), "markers": markers}


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("aruco", help="ArUco markers: detect in images, calibrate a camera, "
                       "print markers, map them",
                       description="Printed ArUco markers as a reference: find them in real "
                       "photos, calibrate a camera from ChArUco photos, print markers, map "
                       "hand-placed markers from frames of a walk.")
    group = p.add_subparsers(dest="aruco_command", required=True, metavar="ACTION")
    _add_detect(group)
    _add_calibrate_camera(group)
    _add_print(group)
    _add_map(group)
