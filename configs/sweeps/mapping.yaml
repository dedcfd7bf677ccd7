# Hand-placed markers: how far off their plan the markers but the anchors were placed (1, 3,
# 10 cm and degrees; 2 mm off the wall) x whether they are mapped from each run's calibration
# recordings (calibration.map_markers, with a 5 mm wall prior) or the poses are solved on the
# layout as planned, on the paper's protocol of configs/aruco.yaml; graph_corners compared
# with the other calibrations (it maps the markers again, along with eye_T_camera).
#   coloc-fg sweep configs/sweeps/mapping.yaml --out results/mapping
base: ../aruco.yaml
set: ["figures=false", "sharing.compare=[]", "aruco.layout.wall_error_m=0.002",
      "calibration.mapping.wall_sigma_m=0.005",
      "calibration.compare=[paper, tsai, graph, graph_corners]"]
grid:
  calibration.map_markers: [false, true]
zip:
  aruco.layout.placement_error_m: [0.01, 0.03, 0.1]
  aruco.layout.placement_error_deg: [1.0, 3.0, 10.0]
seeds: [0, 1, 2]
