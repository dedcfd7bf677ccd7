# How much the room cameras' calibration matters, and what refining it with the corners
# gives: configs/aruco_room_cameras.yaml with the cameras' calibrated room poses exact, off by
# 1 mm / 0.05 degrees per axis (the config's), and off by 3 mm / 0.15 degrees; the cubes'
# poses (smoothed), their corners with each camera's pose refined (smoothed_corners) and on
# the cameras as calibrated (smoothed_corners_held).
#   coloc-fg sweep configs/sweeps/room_calibration.yaml --out results/room_calibration
#   coloc-fg compare results/room_calibration
base: ../aruco_room_cameras.yaml
set:
  - "calibration.compare=[]"
  - "figures=false"
  - "sharing.compare=[]"
  - >-
    strategies=[{name: smoothed, params: {backend: gtsam_fixed_lag}},
    {name: smoothed, label: smoothed_corners,
     params: {backend: gtsam_fixed_lag, backend_params: {factors: corners}}},
    {name: smoothed, label: smoothed_corners_held,
     params: {backend: gtsam_fixed_lag,
              backend_params: {factors: corners, refine_cameras: false}}}]
zip:
  aruco.room.pose_error_m: [0.0, 0.001, 0.003]
  aruco.room.pose_error_deg: [0.0, 0.05, 0.15]
seeds: [0, 1, 2]
