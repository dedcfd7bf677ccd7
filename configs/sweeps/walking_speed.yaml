# Walking speed x strategy: the 70 ms of mocap latency cost more the faster people walk.
#   coloc-fg sweep configs/sweeps/walking_speed.yaml
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false",
      "scenarios=[{name: patrol, repetitions: 5}, {name: circle, repetitions: 5}]"]
zip:
  walk.speed_mps: [0.4, 0.6, 0.9, 1.2]
  walk.sidestep_speed_mps: [0.3, 0.4, 0.6, 0.8]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
