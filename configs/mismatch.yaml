# Estimators that do not know the simulator: every strategy at its defaults (the backends
# adaptive) while the simulated truth moves away from what they assume, one axis at a time
# from the paper's protocol: the headset's drift (its four random walks at 0.25x, 1x, 4x and
# 16x the defaults), the mocap's noise (0.5x, 4x), its latency (20, 150 ms; 70 at the
# centre) and the relocalisation rate (0, 0.2, 1 per minute; 0.05 at the centre). Beside
# smoothed: the same with the noise model fixed, and the oracle handed the true drift and
# noise. Calibration by the graph for every point (at 16x drift the paper's method refuses
# its 60 s recording), with its built-in noise constants (calibration.noise=model: as the
# study was measured; "auto" would fit the noise of every point's recordings, ~15 s each).
#   coloc-fg sweep configs/mismatch.yaml --out results/mismatch
#   coloc-fg compare results/mismatch --baseline threshold
base: paper.yaml
set: ["calibration.method=graph", "calibration.noise=model", "calibration.compare=[]",
      "figures=false",
      "scenarios=[{name: line, repetitions: 5}, {name: patrol, repetitions: 5}, {name: circle, repetitions: 5}, {name: multi_user, users: 2, cycles: 4, runs: 1}]",
      "sharing.compare=[]",
      "strategies=[{name: one_time}, {name: continuous}, {name: threshold, params: {threshold_m: 0.10, compare_raw_body: false}}, {name: smoothed}, {name: smoothed, label: smoothed_fixed, params: {backend_params: {adaptive: false}}}, {name: smoothed, label: smoothed_oracle, params: {oracle: true}}, {name: smoothed, label: smoothed_kf, params: {backend: filterpy_kf}}, {name: smoothed, label: smoothed_kf_oracle, params: {backend: filterpy_kf, oracle: true}}]"]
zip:
  headset.pos_rw_per_sqrt_s:     [0.00025, 0.001, 0.004, 0.016, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001]
  headset.pos_rw_per_sqrt_m:     [0.001, 0.004, 0.016, 0.064, 0.004, 0.004, 0.004, 0.004, 0.004, 0.004, 0.004]
  headset.yaw_rw_per_sqrt_s_deg: [0.0025, 0.01, 0.04, 0.16, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01]
  headset.yaw_rw_per_sqrt_m_deg: [0.0125, 0.05, 0.2, 0.8, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
  mocap.noise_pos_m:             [0.0005, 0.0005, 0.0005, 0.0005, 0.00025, 0.002, 0.0005, 0.0005, 0.0005, 0.0005, 0.0005]
  mocap.noise_rot_deg:           [0.1, 0.1, 0.1, 0.1, 0.05, 0.4, 0.1, 0.1, 0.1, 0.1, 0.1]
  mocap.latency_ms:              [70, 70, 70, 70, 70, 70, 20, 150, 70, 70, 70]
  headset.reloc_per_min:         [0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 0, 0.2, 1.0]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
