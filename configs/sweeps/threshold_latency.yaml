# Threshold x mocap latency x strategy: how much of threshold's error is the mocap's lateness.
#   coloc-fg sweep configs/sweeps/threshold_latency.yaml
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false",
      "scenarios=[{name: line, repetitions: 5}, {name: patrol, repetitions: 5}]"]
grid:
  mocap.latency_ms: [20, 70, 120]
  strategies.2.params.threshold_m: [0.05, 0.10]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
