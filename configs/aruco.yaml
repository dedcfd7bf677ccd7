# The paper's protocol with printed ArUco markers instead of motion capture: a camera on each
# headset (headset_camera) sees markers on the walls of the 7 m x 7 m room. Simulation only.
#   coloc-fg run configs/aruco.yaml --out results/aruco
# The fast mode models OpenCV's detector (fitted to the rendered mode); for rendered images
# detected by OpenCV's ArucoDetector itself (slower):
#   coloc-fg run configs/aruco.yaml --set aruco.mode=rendered --out results/aruco_rendered
experiment: aruco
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
  - name: smoothed                    # the markers' corners in the graph instead of poses
    label: smoothed_corners
    params: {backend: gtsam_fixed_lag, backend_params: {factors: corners}}
  - name: smoothed                    # the corners in the Kalman filter's update
    label: smoothed_kf_corners
    params: {backend: filterpy_kf, backend_params: {factors: corners}}

walk:
  speed_mps: 0.6
  sidestep_speed_mps: 0.4

headset:
  reloc_per_min: 0.05

reference: aruco
aruco:
  setup: headset_camera   # a camera on each headset, markers fixed in the room
  mode: fast              # fast (the detector's model) or rendered (images, OpenCV's detector)
  rate_hz: 30.0
  width: 1280
  height: 960
  focal_px: 800.0
  exposure_ms: 4.0
  latency_ms: 60.0        # capture to arrival
  layout:                 # the default room: 56 markers of 0.2 m on the walls, two rows
    dictionary: DICT_4X4_100
    size_m: 0.2
    side_m: 7.0
    spacing_m: 1.0
    heights_m: [1.2, 2.0]
    placement_error_m: 0.0    # every marker where the layout has it; placed by hand (off by
    placement_error_deg: 0.0  # cm) and mapped: configs/sweeps/mapping.yaml
    wall_error_m: 0.0

calibration:
  method: paper
  duration_s: 60.0
  compare: [paper, tsai, graph]
  map_markers: false      # true: map the markers but the anchors from the calibration recordings

network:
  preset: lan
  clock_offset_s: 600.0
  clock_drift_ppm: 20.0

sharing:
  method: kalman
  compare: [newest, interpolate, extrapolate, kalman]

figures: true
