"""coloc-fg aruco detect, calibrate-camera and print, on OpenCV's real photographs; map, on
rendered frames."""

import json

import numpy as np
import pytest

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import Camera, read_camera, write_camera
from coloc_fg.aruco.mapping import MappingWarning
from coloc_fg.aruco.markers import read_layout, room_layout, write_layout
from coloc_fg.cli import main
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel, LayoutSpec
from coloc_fg.sim.render import MarkerRenderer
from coloc_fg.sim.scenario import placed_layout

from .conftest import data_file


def test_detect_prints_ids_corners_and_poses(capsys):
    photo = str(data_file("aruco_opencv", "singlemarkersoriginal.jpg"))
    cam = str(data_file("aruco_opencv", "tutorial_camera_params.yml"))
    assert main(["aruco", "detect", photo, "--dictionary", "DICT_6X6_250"]) == 0
    out = capsys.readouterr().out
    assert "6 marker(s)" in out and "id  203" in out
    assert main(["aruco", "detect", photo, "--dictionary", "DICT_6X6_250", "--camera", cam,
                 "--marker-m", "0.05", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert (row["width"], row["height"]) == (640, 480)
    assert [m["id"] for m in row["markers"]] == [23, 40, 62, 98, 124, 203]
    pose = np.array(row["markers"][0]["camera_T_marker"])
    assert 0.3 < pose[2, 3] < 2.0 and row["markers"][0]["ambiguity"] < 0.5


def test_calibrate_camera_writes_a_file_opencv_reads(tmp_path, capsys):
    import cv2

    out = tmp_path / "cam.yaml"
    photos = [str(data_file("aruco_opencv", name))
              for name in ("choriginal.jpg", "chocclusion_original.jpg")]
    assert main(["aruco", "calibrate-camera", *photos, "--charuco", "5x7", "--square-m",
                 "0.04", "--marker-m", "0.02", "--dictionary", "DICT_6X6_250", "--out",
                 str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 view(s) used" in text and f"wrote {out}" in text
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    for key in ("camera_matrix", "distortion_coefficients"):
        assert fs.getNode(key).mat() is not None
    assert fs.getNode("avg_reprojection_error").real() < 1.0
    assert int(fs.getNode("image_width").real()) == 640
    fs.release()
    cam = read_camera(out)
    # two photos of one pose: the principal point is held at the centre, the focal length
    # is what the board's perspective gives
    assert cam.camera_matrix[0, 2] == pytest.approx(319.5)
    assert 400 < cam.camera_matrix[0, 0] < 900


def test_print_writes_pages(tmp_path, capsys):
    assert main(["aruco", "print", "--dictionary", "DICT_4X4_50", "--ids", "0-3",
                 "--size-m", "0.04", "--out", str(tmp_path / "m.png")]) == 0
    assert f"wrote {tmp_path / 'm.png'}" in capsys.readouterr().out


@pytest.mark.parametrize("args, message", [
    (["detect", "x.png", "--dictionary", "DICT_4X4_50", "--marker-m", "0.1"],
     "--camera and --marker-m go together"),
    (["detect", "/nonexistent.png", "--dictionary", "DICT_4X4_50"], "no such image"),
    (["detect", "x.png", "--dictionary", "DICT_5"], "unknown ArUco dictionary 'DICT_5'"),
    (["print", "--dictionary", "DICT_4X4_50", "--ids", "70", "--size-m", "0.1", "--out",
      "m.pdf"], "holds ids 0-49"),
    (["calibrate-camera", "x.png", "--charuco", "5by7", "--square-m", "0.04", "--marker-m",
      "0.02", "--dictionary", "DICT_6X6_250", "--out", "c.yaml"], "COLSxROWS"),
    (["map", "x.png", "--camera", "c.yaml", "--layout", "l.yaml", "--out", "l.yaml"],
     "--out l.yaml is the planned layout"),
    (["map", "x.png", "--camera", "c.yaml", "--layout", "room", "--out", "m.yaml"],
     "no anchor marker was seen"),
    (["map", "nothing/", "--camera", "c.yaml", "--layout", "room", "--out", "m.yaml"],
     "no such image, folder of frames or video"),
])
def test_bad_arguments_are_one_line_and_status_2(tmp_path, monkeypatch, capsys, args, message):
    import cv2

    monkeypatch.chdir(tmp_path)
    cv2.imwrite("x.png", np.full((50, 50), 255, np.uint8))
    write_camera("c.yaml", Camera.pinhole(50, 50, 40.0))
    write_layout("l.yaml", room_layout())
    assert main(["aruco", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coloc-fg: error: ") and message in err and err.count("\n") == 1


def test_map_recovers_hand_placed_markers_from_rendered_frames(tmp_path, capsys):
    """20 s of the calibration walk rendered at 640x480 (OpenCV's detector on the images),
    the room's markers 3 cm / 3 degrees off the planned layout (38 mm on average). OpenCV's
    corners sit inside the rendered squares (2 % smaller at this size), so without a wall
    prior every marker is mapped deeper (76 mm off on average) and the map warns; with a
    5 mm one it is within 1 cm (measured: 2.9 mm mean, 4.6 mm worst), the anchors as
    planned, and the report says what it moved."""
    import cv2

    model = ArucoModel(width=640, height=480, focal_px=400.0,
                       layout=LayoutSpec(placement_error_m=0.03, placement_error_deg=3.0))
    truth, planned = placed_layout(model, 0), model.layout.build()
    user = simulate("calibration", SimConfig(duration_s=20.0, reference="aruco", aruco=model),
                    seed=0).users[0]
    frames = tmp_path / "frames"
    frames.mkdir()
    renderer = MarkerRenderer(model.camera(), truth)
    rng = np.random.default_rng(0)
    world_T_camera = user.truth.world_T_eye.interpolate(user.reference.capture_stamps).poses \
        @ geo.inverse(user.truth.body_T_eye)
    for k, pose in enumerate(world_T_camera):
        cv2.imwrite(str(frames / f"{k:05d}.png"), renderer.render(geo.inverse(pose), None, rng))
    write_camera(tmp_path / "cam.yaml", model.camera())
    write_layout(tmp_path / "planned.yaml", planned)
    out = tmp_path / "mapped.yaml"
    args = ["aruco", "map", str(frames), "--camera", str(tmp_path / "cam.yaml"), "--layout",
            str(tmp_path / "planned.yaml"), "--out", str(out)]
    anchor = np.asarray(planned.anchor)

    def errors():
        miss = geo.inverse(read_layout(out).world_T_marker) @ truth.world_T_marker
        return np.linalg.norm(miss[~anchor, :3, 3], axis=1)

    with pytest.warns(MappingWarning, match=r"moved -[0-9.]+ mm along their normals.*a wall "
                      r"prior \(wall_sigma_m"):
        assert main(args) == 0
    assert errors().mean() > 0.04
    capsys.readouterr()
    assert main([*args, "--wall-sigma-m", "0.005"]) == 0
    text = capsys.readouterr().out
    assert f"{len(world_T_camera)} frame(s)" in text and f"wrote {out}" in text
    np.testing.assert_allclose(read_layout(out).world_T_marker[anchor],
                               planned.world_T_marker[anchor], atol=1e-6)
    assert errors().max() < 0.01 and errors().mean() < 0.004
    assert main([*args, "--wall-sigma-m", "0.005", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    moved = [m for m in report["markers"] if m["mapped"]]
    assert len(moved) == 52 and all(m["moved_mm"] > 0 and m["sigma_mm"] > 0 for m in moved)
