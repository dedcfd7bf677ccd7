"""coloc-fg aruco detect, calibrate-camera and print, on OpenCV's real photographs."""

import json

import numpy as np
import pytest

from coloc_fg.aruco.camera import read_camera
from coloc_fg.cli import main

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
])
def test_bad_arguments_are_one_line_and_status_2(tmp_path, monkeypatch, capsys, args, message):
    import cv2

    monkeypatch.chdir(tmp_path)
    cv2.imwrite("x.png", np.full((50, 50), 255, np.uint8))
    assert main(["aruco", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coloc-fg: error: ") and message in err and err.count("\n") == 1
