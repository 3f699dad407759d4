# @package _global_
# The pusher's rotations about z scanned from 0 to 180 degrees in steps of 5, and the four
# mirror lines its square pen suggests, for the random policy (hold 5: the arm knocks the ball
# into a wall in 46% of episodes, so the walls' symmetry is what the data can show). The
# physics says D4: the walls' C4, not C8, and both diagonal mirrors. report.closure runs
# rot270_z too; groups.md names the group.
#   python -m symsweep +experiment=scan_pusher -m
defaults:
  - override /env: pusher
  - override /policy: random_pusher
  - override /transform: custom
  - override /hydra/launcher: local

experiment_name: scan_pusher
data:
  n_traj: 5000
report:
  closure: true

hydra:
  sweeper:
    params:
      env: pusher
      policy: random_pusher
      transform.spec: rot0_z,rot5_z,rot10_z,rot15_z,rot20_z,rot25_z,rot30_z,rot35_z,rot40_z,rot45_z,rot50_z,rot55_z,rot60_z,rot65_z,rot70_z,rot75_z,rot80_z,rot85_z,rot90_z,rot95_z,rot100_z,rot105_z,rot110_z,rot115_z,rot120_z,rot125_z,rot130_z,rot135_z,rot140_z,rot145_z,rot150_z,rot155_z,rot160_z,rot165_z,rot170_z,rot175_z,rot180_z,mirror0_z,mirror45_z,mirror90_z,mirror135_z
