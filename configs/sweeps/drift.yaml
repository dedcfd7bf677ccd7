# The headset's SLAM drift (all four random walks together) x strategy, the estimators at their
# defaults: how the strategies hold up when the drift is not what they assume.
#   coloc-fg sweep configs/sweeps/drift.yaml
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false",
      "scenarios=[{name: line, repetitions: 5}, {name: circle, repetitions: 5}]"]
zip:
  headset.pos_rw_per_sqrt_s: [0.0005, 0.001, 0.004]
  headset.pos_rw_per_sqrt_m: [0.002, 0.004, 0.016]
  headset.yaw_rw_per_sqrt_s_deg: [0.005, 0.01, 0.04]
  headset.yaw_rw_per_sqrt_m_deg: [0.025, 0.05, 0.2]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
