# Every strategy on a real recording: a Meta Quest Pro on a UR5e robot arm replaying human
# head motion (../shared/data/quest_pro_ur5e, see its SOURCES.md). The robot's tool pose plays
# the mocap; its rate (30 Hz) and latency are as recorded (the bag's receive time); the clock
# offset between headset and robot is estimated by the calibration on the calib run.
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
calibration:
  method: paper
