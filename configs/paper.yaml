# The paper's evaluation protocol in simulation, every strategy side by side.
#   coloc-fg run configs/paper.yaml --out results/paper
# Values not given here are the built-in defaults (see results/paper/config.resolved.yaml).
experiment: paper
seeds: [0, 1, 2]
rate_hz: 100            # Unity FixedUpdate, as the paper logged

scenarios:
  - {name: line, repetitions: 10}     # 10 continuous repetitions, no restart between
  - {name: patrol, repetitions: 10}
  - {name: circle, repetitions: 10}
  - {name: multi_user, users: 2, cycles: 4, runs: 3}   # 3 runs of 4 fist-bump cycles
  # a person's real head motion in VR gameplay (OptiTrack, ../shared/data; 112 s), with the
  # simulated SLAM and mocap on top; skipped, with a warning, where the data is not there
  - name: gameplay
    motion: recorded
    head_motion:
      path: ../../shared/data/head_motion_optitrack/real_world_head_movement_example_0.bag
      format: "rosbag:/optitrack_node/rigid_body_0"
      options: {up: y}      # Motive's Y-up frame

strategies:
  - {name: one_time}
  - {name: continuous}
  - name: threshold                   # the paper's baseline, as published: 10 cm
    params: {threshold_m: 0.10, compare_raw_body: false}
  - name: smoothed                    # bounded corrections toward the factor graph's estimate
    params: {backend: gtsam_fixed_lag}
  - name: smoothed
    label: smoothed_kf                # the same with the Kalman-filter baseline
    params: {backend: filterpy_kf}

walk:
  speed_mps: 0.6          # careful walking along a guided circuit in VR
  sidestep_speed_mps: 0.4 # the circle: walking sideways facing the centre

headset:
  reloc_per_min: 0.05     # a Quest 2 in a well-lit lab rarely loses tracking

mocap:
  latency_ms: 70.0        # the paper's cross-correlation estimate (7 frames at 100 Hz)

calibration:
  method: paper           # the paper's Umeyama + least-squares refinement
  duration_s: 60.0
  # every method is compared on each user's calibration recording; graph is the factor graph
  compare: [paper, shah, li, tsai, park, horaud, andreff, daniilidis, graph]
  # multi-user runs: graph calibrates all users in one graph with one clock offset
  shared_clock_offset: false

network:
  preset: lan             # lan, congested_wifi or ideal; values given beside it override it
  clock_offset_s: 600.0   # each headset's clock is off true time by up to this ...
  clock_drift_ppm: 20.0   # ... and drifts by up to this

sharing:
  method: kalman          # how users render each other: newest, interpolate, extrapolate, kalman
  compare: [newest, interpolate, extrapolate, kalman]   # also evaluated, as <metric>@<method>

figures: true             # figures/: error over time per run, top-down views, the summary
rerun: false              # true (or coloc-fg run --rerun): a rerun recording of every run
