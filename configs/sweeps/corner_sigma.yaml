# How much the corners should weigh: smoothed_corners at corner_sigma_px 0.3 to 2 (the default
# is 1), and with the sigma learned from the corners' misses (corner_noise: learned), against
# the poses (smoothed), on line and circle, with the true calibration and with the paper's
# (the config's). The README's table of the corner sigma.
#   coloc-fg sweep configs/sweeps/corner_sigma.yaml --out results/corner_sigma
base: ../aruco.yaml
set:
  - "calibration.compare=[]"
  - "figures=false"
  - "sharing.compare=[]"
  - "scenarios=[{name: line, repetitions: 3}, {name: circle, repetitions: 3}]"
  - >-
    strategies=[{name: smoothed, params: {backend: gtsam_fixed_lag}},
    {name: smoothed, label: c03, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_sigma_px: 0.3}}},
    {name: smoothed, label: c05, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_sigma_px: 0.5}}},
    {name: smoothed, label: c07, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_sigma_px: 0.7}}},
    {name: smoothed, label: c10, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners}}},
    {name: smoothed, label: c15, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_sigma_px: 1.5}}},
    {name: smoothed, label: c20, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_sigma_px: 2.0}}},
    {name: smoothed, label: learned, params: {backend: gtsam_fixed_lag,
     backend_params: {factors: corners, corner_noise: learned}}}]
grid:
  calibration.method: [truth, paper]
seeds: [0, 1, 2]
