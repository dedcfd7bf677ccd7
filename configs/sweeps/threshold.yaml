# The paper's threshold against co-location error and visible jumps, beside smoothed
# (was experiments/threshold_sweep.py). The threshold strategy is strategies.2.
#   coloc-fg sweep configs/sweeps/threshold.yaml && coloc-fg compare results/threshold
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false", "scenarios=[{name: patrol, repetitions: 10}]"]
grid:
  strategies.2.params.threshold_m: [0.02, 0.05, 0.10, 0.20]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
