# Every strategy on the real Quest + OptiTrack example (../shared/data/quest_optitrack_example,
# see its SOURCES.md): 14 s of a Quest headset (Unity log, stamps already shifted onto the
# OptiTrack's clock) and its OptiTrack rigid body at 120 Hz, whose up axis is -Y. There is no
# separate calibration recording: the run calibrates itself (the factor graph, its noise
# fitted to the run). The OptiTrack's latency is not in the files: 10 ms is assumed (Motive's
# stated latency is a few milliseconds plus the network).
#   coloc-fg run configs/quest_optitrack.yaml --out results/quest_optitrack
experiment: quest_optitrack
scenarios: []
figures: false
recordings:
  - name: example
    headset: {path: ../../shared/data/quest_optitrack_example/unity.csv, format: unity-csv}
    mocap: {path: ../../shared/data/quest_optitrack_example/opti.csv, format: "optitrack-csv:-y"}
    latency_ms: 10.0
strategies:
  - {name: one_time}
  - {name: continuous}
  - {name: threshold, params: {threshold_m: 0.10}}
  - {name: smoothed, params: {backend: gtsam_fixed_lag}}
  - {name: smoothed, label: smoothed_kf, params: {backend: filterpy_kf}}
calibration:
  method: graph
  noise: auto
