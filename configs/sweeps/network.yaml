# Remote users under each network preset: every strategy, every rendering method
# (sharing.compare: newest, interpolate, extrapolate, kalman) on the same packets.
#   coloc-fg sweep configs/sweeps/network.yaml --out results/network
#   python experiments/remote_users.py results/network
base: ../paper.yaml
set: ["calibration.compare=[]", "figures=false", "scenarios=[{name: multi_user, runs: 1}]"]
grid:
  network.preset: [lan, congested_wifi, ideal]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
