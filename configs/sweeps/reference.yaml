# Mocap against printed markers, every strategy, on the same motions and headsets: the
# paper's protocol of configs/aruco.yaml with reference: mocap and reference: aruco.
#   coloc-fg sweep configs/sweeps/reference.yaml && coloc-fg compare results/reference
base: ../aruco.yaml
set: ["calibration.compare=[]", "figures=false", "sharing.compare=[]"]
grid:
  reference: [mocap, aruco]
seeds: [0, 1, 2]
