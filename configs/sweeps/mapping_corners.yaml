# The mapped half of mapping.yaml with the two graph calibrations only: eye_T_camera by the
# graph on the poses and by graph_corners on the corners (which maps the markers again along),
# for the markers 1, 3 and 10 cm / degrees off their plan (2 mm off the wall), each run's
# calibration recordings mapped with a 5 mm wall prior. The calibrations depend on no
# strategy: threshold alone keeps the run short. The rest of the settings are mapping.yaml's
# (tests/test_sweep.py holds the two in step).
#   coloc-fg sweep configs/sweeps/mapping_corners.yaml --out results/mapping_corners
base: ../aruco.yaml
set: ["figures=false", "sharing.compare=[]", "aruco.layout.wall_error_m=0.002",
      "calibration.mapping.wall_sigma_m=0.005", "calibration.map_markers=true",
      "calibration.compare=[graph, graph_corners]", "strategies=[{name: threshold}]"]
zip:
  aruco.layout.placement_error_m: [0.01, 0.03, 0.1]
  aruco.layout.placement_error_deg: [1.0, 3.0, 10.0]
seeds: [0, 1, 2]
