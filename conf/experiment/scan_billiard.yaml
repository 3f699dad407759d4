# @package _global_
# The billiard's rotations scanned from 0 to 180 degrees in steps of 5: which angles are
# symmetries? (The box answers: multiples of 90 only.) rot0 is the identity control.
#   python -m symsweep +experiment=scan_billiard -m
# The mirror lines (a sweep of mirrors lists identity as its control):
#   python -m symsweep +experiment=quick experiment_name=scan_billiard_mirrors transform=custom \
#       'transform.spec=identity,mirror0_z,mirror30_z,mirror45_z,mirror90_z,mirror135_z' -m
defaults:
  - override /env: billiard
  - override /transform: rotate_by
  - override /hydra/launcher: local

experiment_name: scan_billiard
data:
  n_traj: 5000

hydra:
  sweeper:
    params:
      env: billiard
      policy: random
      transform.angle: range(0,181,5)
