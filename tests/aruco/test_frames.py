"""A recording's camera frames as the reference (kind aruco_frames): frames rendered from a
simulated walk, written as image files or a video, read back, and run as a recording."""

import numpy as np
import pytest
import yaml

from coloc_fg import geometry as geo
from coloc_fg.aruco.camera import write_camera
from coloc_fg.aruco.frames import read_aruco_frames
from coloc_fg.aruco.markers import read_layout, room_layout, write_layout
from coloc_fg.aruco.stream import relocated
from coloc_fg.config import load_config
from coloc_fg.errors import FormatError
from coloc_fg.experiment import run_experiment
from coloc_fg.io import write_trajectory
from coloc_fg.sim import SimConfig, simulate
from coloc_fg.sim.camera import ArucoModel, LayoutSpec
from coloc_fg.sim.render import MarkerRenderer
from coloc_fg.sim.scenario import placed_layout

MODEL = ArucoModel(width=640, height=480, focal_px=400.0)


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """30 s of the calibration walk: the headset's log, the camera's frames named by their
    stamps, the camera file and the layout file, and the truth."""
    import cv2

    folder = tmp_path_factory.mktemp("rec")
    sc = simulate("calibration", SimConfig(duration_s=30.0, reference="aruco", aruco=MODEL),
                  seed=0)
    user = sc.users[0]
    layout = room_layout()
    write_layout(folder / "layout.yaml", layout)
    write_camera(folder / "cam.yaml", MODEL.camera())
    frames = folder / "frames"
    frames.mkdir()
    renderer = MarkerRenderer(MODEL.camera(), layout)
    rng = np.random.default_rng(0)
    eye_T_camera = geo.inverse(user.truth.body_T_eye)
    stamps = user.reference.capture_stamps
    world_T_camera = user.truth.world_T_eye.interpolate(stamps).poses @ eye_T_camera
    for t, pose in zip(stamps, world_T_camera, strict=True):
        cv2.imwrite(str(frames / f"{t:.6f}.png"), renderer.render(geo.inverse(pose), None, rng))
    write_trajectory(folder / "headset.tum", user.headset.track_T_eye, "tum")
    return folder, user, world_T_camera


def test_layout_files_round_trip(tmp_path):
    layout = room_layout()
    write_layout(tmp_path / "l.yaml", layout)
    back = read_layout(tmp_path / "l.yaml")
    assert back.ids == layout.ids and back.anchor == layout.anchor
    np.testing.assert_allclose(back.world_T_marker, layout.world_T_marker, atol=1e-6)


def test_frames_give_the_cameras_poses(recording):
    folder, user, world_T_camera = recording
    stream = read_aruco_frames(folder / "frames", "../cam.yaml", "../layout.yaml",
                               latency_ms=60.0)
    assert stream.kind == "aruco" and len(stream) == len(world_T_camera)
    np.testing.assert_allclose(stream.capture_stamps, user.reference.capture_stamps,
                               atol=1e-6)
    np.testing.assert_allclose(stream.arrival_stamps - stream.capture_stamps, 0.060)
    m = stream.measured
    assert m.mean() > 0.7
    err = np.linalg.norm(stream.world_T_body[m][:, :3, 3] - world_T_camera[m][:, :3, 3], axis=1)
    assert np.median(err) < 0.01
    # each pose's corners: where the true camera sees them, to the detector's noise
    misses = []
    for k in np.flatnonzero(m):
        view = stream.corners.view(k)
        p = geo.transform_points(geo.inverse(world_T_camera[k]), view.points_xyz)
        misses.append(view.focal_px * (view.normalised - p[:, :2] / p[:, 2:]))
    assert np.median(np.abs(np.concatenate(misses))) < 0.5  # px
    assert all(stream.corners.view(k) is None for k in np.flatnonzero(~m))


def test_a_video_with_a_stamps_file(recording, tmp_path):
    import cv2

    folder, user, _ = recording
    names = sorted((folder / "frames").iterdir())[:30]
    video = cv2.VideoWriter(str(tmp_path / "v.avi"), cv2.VideoWriter_fourcc(*"MJPG"), 30,
                            (640, 480))
    for name in names:
        video.write(cv2.imread(str(name)))
    video.release()
    (tmp_path / "v.txt").write_text("".join(f"{n.stem}\n" for n in names))
    stream = read_aruco_frames(tmp_path / "v.avi", str(folder / "cam.yaml"), "room",
                               stamps="v.txt")
    assert len(stream) == 30 and stream.measured.mean() > 0.5
    (tmp_path / "short.txt").write_text("".join(f"{n.stem}\n" for n in names[:20]))
    with pytest.raises(FormatError, match="more frames than the 20 stamps"):
        read_aruco_frames(tmp_path / "v.avi", str(folder / "cam.yaml"), "room",
                          stamps="short.txt")


def test_bad_frames_are_named(recording, tmp_path):
    folder, _, _ = recording
    cam = str(folder / "cam.yaml")
    (tmp_path / "a.png").write_bytes(b"no png")
    with pytest.raises(FormatError, match="a.png: the name is not a stamp"):
        read_aruco_frames(tmp_path, cam, "room")
    (tmp_path / "a.png").rename(tmp_path / "1.5.png")
    with pytest.raises(FormatError, match="1.5.png: not an image"):
        read_aruco_frames(tmp_path, cam, "room")
    (tmp_path / "s.txt").write_text("1.5.png 1.5\nno-stamp\n")
    with pytest.raises(FormatError, match=r"s.txt:2: expected NAME STAMP_S"):
        read_aruco_frames(tmp_path, cam, "room", stamps="s.txt")


def test_a_recording_config_runs_every_strategy_on_frames(recording):
    folder, user, _ = recording
    config = folder / "rec.yaml"
    config.write_text(yaml.safe_dump({
        "experiment": "frames", "scenarios": [], "figures": False,
        "calibration": {"method": "paper", "compare": []},
        "recordings": [{"name": "walk", "headset": {"path": "headset.tum", "format": "tum"},
                        "reference": {"kind": "aruco_frames", "path": "frames",
                                      "options": {"camera": "../cam.yaml",
                                                  "layout": "../layout.yaml",
                                                  "latency_ms": 60.0}}}]}))
    result = run_experiment(load_config(config))
    rows = {(r.strategy, r.metric): r.value for r in result.rows}
    for strategy in ("one_time", "continuous", "threshold", "smoothed", "smoothed_kf"):
        assert np.isfinite(rows[(strategy, "ate_rmse")])
    # the calibration found the camera's offset from the frames: the model fits the poses
    # to a few millimetres, and smoothed follows them within a centimetre
    cal = {r.metric: r.value for r in result.calibration_rows}
    assert cal["calib_residual"] < 0.01
    assert rows[("smoothed", "ate_rmse")] < 0.01


def test_a_recording_maps_its_hand_placed_markers_from_its_own_frames(tmp_path):
    """10 s of rendered frames of markers 3 cm / 3 degrees off the layout file: solved on the
    file, no image gives a pose (its markers disagree); with map_markers (a 5 mm wall prior)
    as many as on the true layout, their median error within 1.5 cm (measured: 10.9 mm, 6.2
    mm on the true layout: 10 s of frames make a rougher map than a 60 s walk)."""
    import cv2

    model = ArucoModel(width=640, height=480, focal_px=400.0,
                       layout=LayoutSpec(placement_error_m=0.03, placement_error_deg=3.0))
    truth = placed_layout(model, 0)
    user = simulate("calibration", SimConfig(duration_s=10.0, reference="aruco", aruco=model),
                    seed=0).users[0]
    write_layout(tmp_path / "layout.yaml", model.layout.build())
    write_camera(tmp_path / "cam.yaml", model.camera())
    frames = tmp_path / "frames"
    frames.mkdir()
    renderer = MarkerRenderer(model.camera(), truth)
    rng = np.random.default_rng(0)
    stamps = user.reference.capture_stamps
    world_T_camera = user.truth.world_T_eye.interpolate(stamps).poses \
        @ geo.inverse(user.truth.body_T_eye)
    for t, pose in zip(stamps, world_T_camera, strict=True):
        cv2.imwrite(str(frames / f"{t:.6f}.png"), renderer.render(geo.inverse(pose), None, rng))

    def median_error_m(stream):
        m = stream.measured
        return np.median(np.linalg.norm(stream.world_T_body[m][:, :3, 3]
                                        - world_T_camera[m][:, :3, 3], axis=1)), m.mean()

    planned = read_aruco_frames(frames, "../cam.yaml", "../layout.yaml")
    mapped = read_aruco_frames(frames, "../cam.yaml", "../layout.yaml", map_markers=True,
                               wall_sigma_m=0.005)
    assert not planned.measured.any()
    error, posed = median_error_m(mapped)
    _, posed_on_truth = median_error_m(relocated(mapped, truth, model.camera()))
    assert error < 0.015 and posed > 0.7 and posed >= posed_on_truth - 0.05
