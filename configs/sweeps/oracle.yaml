# What not knowing the SLAM drift costs: the headset's four random walks at 0.25x, 1x and
# 4x the defaults (at 16x the paper's calibration refuses its recordings), the estimators at
# theirs (adaptive), beside the same backends handed the true drift and noise (the oracle of
# smoothed: what knowing them could give, never a default). configs/mismatch.yaml is the
# whole study (also mocap noise, latency, relocalisations; every scenario).
#   coloc-fg sweep configs/sweeps/oracle.yaml --out results/oracle
#   coloc-fg compare results/oracle --baseline smoothed
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false",
      "scenarios=[{name: line, repetitions: 5}, {name: circle, repetitions: 5}]",
      "strategies=[{name: threshold}, {name: smoothed}, {name: smoothed, label: smoothed_oracle, params: {oracle: true}}, {name: smoothed, label: smoothed_kf, params: {backend: filterpy_kf}}, {name: smoothed, label: smoothed_kf_oracle, params: {backend: filterpy_kf, oracle: true}}]"]
zip:
  headset.pos_rw_per_sqrt_s: [0.00025, 0.001, 0.004]
  headset.pos_rw_per_sqrt_m: [0.001, 0.004, 0.016]
  headset.yaw_rw_per_sqrt_s_deg: [0.0025, 0.01, 0.04]
  headset.yaw_rw_per_sqrt_m_deg: [0.0125, 0.05, 0.2]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
