# How a marker pose should be weighed: by the measurement noise the backend learns online,
# alike for every pose (smoothed, smoothed_kf), or by the pose's own covariance from the PnP
# Jacobian (pose_noise: pnp; the _pnp columns), against the corners themselves
# (smoothed_corners); on the paper's protocol of configs/aruco.yaml, with the paper's
# calibration and with the graph's.
#   coloc-fg sweep configs/sweeps/pose_noise.yaml --out results/pose_noise
#   coloc-fg compare results/pose_noise
base: ../aruco.yaml
set:
  - "calibration.compare=[]"
  - "figures=false"
  - "sharing.compare=[]"
  - >-
    strategies=[{name: smoothed, params: {backend: gtsam_fixed_lag}},
    {name: smoothed, label: smoothed_pnp,
     params: {backend: gtsam_fixed_lag, backend_params: {pose_noise: pnp}}},
    {name: smoothed, label: smoothed_kf, params: {backend: filterpy_kf}},
    {name: smoothed, label: smoothed_kf_pnp,
     params: {backend: filterpy_kf, backend_params: {pose_noise: pnp}}},
    {name: smoothed, label: smoothed_corners,
     params: {backend: gtsam_fixed_lag, backend_params: {factors: corners}}}]
grid:
  calibration.method: [paper, graph]
seeds: [0, 1, 2]
