# Every strategy on a real recording: a Meta Quest Pro on a UR5e robot arm replaying human
# head motion (../shared/data/quest_pro_ur5e, see its SOURCES.md). The robot's tool pose plays
# the mocap; its rate (30 Hz) and latency are as recorded (the bag's receive time). The
# calibration on the calib run (the factor graph, its noise fitted to that run) gives the
# tool-to-eye offset and the clock (offset and drift); the sessions run with those, and the
# run's own clock is re-estimated with that offset held for the evaluation (both reported).
#   coloc-fg run configs/quest_pro_ur5e.yaml --out results/quest_pro_ur5e
experiment: quest_pro_ur5e
scenarios: []
figures: false
recordings:
  - name: traj1
    headset: {path: ../../shared/data/quest_pro_ur5e/center_eye_data_traj1.txt, format: quest-raw}
    mocap: {path: ../../shared/data/quest_pro_ur5e/tcp_bags_traj1.bag, format: "rosbag:/my_ur5e/endeffpos"}
    mocap_arrival:
      path: ../../shared/data/quest_pro_ur5e/tcp_bags_traj1.bag
      format: "rosbag:/my_ur5e/endeffpos"
      options: {stamp: bag}
    calibration_headset: {path: ../../shared/data/quest_pro_ur5e/center_eye_data_calib.txt, format: quest-raw}
    calibration_mocap: {path: ../../shared/data/quest_pro_ur5e/tcp_bags_calib.bag, format: "rosbag:/my_ur5e/endeffpos"}
strategies:
  - {name: one_time}
  - {name: continuous}
  - {name: threshold, params: {threshold_m: 0.10}}
  - {name: smoothed, params: {backend: gtsam_fixed_lag}}
  - {name: smoothed, label: smoothed_kf, params: {backend: filterpy_kf}}
calibration:
  method: graph
  noise: auto             # for recordings: the noise fitted to the calibration recording
