# The paper's protocol with printed ArUco markers, outside-in (room_cameras): four cameras in
# the corners of the 7 m x 7 m room, 2.8 m up, see a cube of markers on each headset (a marker
# on its top and on each side), as mocap cameras see a rigid body. Simulation only.
#   coloc-fg run configs/aruco_room_cameras.yaml --out results/aruco_room_cameras
# The fast mode models OpenCV's detector (fitted to the rendered mode); for rendered images
# detected by OpenCV's ArucoDetector itself (slower):
#   coloc-fg run configs/aruco_room_cameras.yaml --set aruco.mode=rendered \
#       --out results/aruco_room_cameras_rendered
experiment: aruco_room_cameras
seeds: [0, 1, 2]
rate_hz: 100

scenarios:
  - {name: line, repetitions: 10}
  - {name: patrol, repetitions: 10}
  - {name: circle, repetitions: 10}
  - {name: multi_user, users: 2, cycles: 4, runs: 3}

strategies:
  - {name: one_time}
  - {name: continuous}
  - name: threshold                   # the paper's baseline, as published: 10 cm
    params: {threshold_m: 0.10, compare_raw_body: false}
  - name: smoothed
    params: {backend: gtsam_fixed_lag}
  - name: smoothed
    label: smoothed_kf
    params: {backend: filterpy_kf}
  - name: smoothed                    # the cubes' corners in the graph instead of their poses,
    label: smoothed_corners           # each room camera's calibrated pose refined too
    params: {backend: gtsam_fixed_lag, backend_params: {factors: corners}}
  - name: smoothed                    # the corners on the cameras as calibrated
    label: smoothed_corners_held
    params: {backend: gtsam_fixed_lag, backend_params: {factors: corners, refine_cameras: false}}
  - name: smoothed                    # the corners (cameras refined) in the Kalman filter
    label: smoothed_kf_corners
    params: {backend: filterpy_kf, backend_params: {factors: corners}}

walk:
  speed_mps: 0.6
  sidestep_speed_mps: 0.4

headset:
  reloc_per_min: 0.05

reference: aruco
aruco:
  setup: room_cameras     # fixed cameras in the room, a cube of markers on each headset
  mode: fast              # fast (the detector's model) or rendered (images, OpenCV's detector)
  rate_hz: 30.0           # every room camera, synchronised
  width: 1280
  height: 960
  focal_px: 800.0         # 77 degrees across
  exposure_ms: 4.0
  latency_ms: 60.0        # capture to arrival
  room:                   # no positions_m: one camera in each corner, aimed at aim_m
    height_m: 2.8
    inset_m: 0.2
    aim_m: [0.0, 0.0, 1.2]
    pose_error_m: 0.001   # the cameras' calibrated room poses are off by this (sigma per axis)
    pose_error_deg: 0.05
  cube:                   # on each headset; user k wears ids first_id + 5k ... + 5k + 4
    dictionary: DICT_4X4_100
    size_m: 0.12
    cube_m: 0.16
    first_id: 0
    offset_pos_m: [-0.03, 0.0, 0.16]   # the cube's centre from the eye centre (x forward, z up)
  layout:
    side_m: 7.0           # the room the cameras' corners are in

calibration:
  method: paper
  duration_s: 60.0
  compare: [paper, tsai, graph]

network:
  preset: lan
  clock_offset_s: 600.0
  clock_drift_ppm: 20.0

sharing:
  method: kalman
  compare: [newest, interpolate, extrapolate, kalman]

figures: true
