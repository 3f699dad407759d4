# @package _global_
# The billiard's rotations scanned from 0 to 180 degrees in steps of 5, and the four mirror
# lines the square suggests (0, 45, 90, 135 degrees): which elements are symmetries, and which
# group do they make? The box answers D4: quarter turns only, and both diagonals.
# rot0_z is the identity control. report.closure runs the one element of D4 the list leaves
# out (rot270_z) as a 42nd cell; groups.md then names the group and checks it.
#   python -m symsweep +experiment=scan_billiard -m
# Hydra's sweeper takes a product of its parameters, so a union of a rotation scan and some
# mirrors is listed as transform.spec values. The rotation part alone, with Hydra's range():
#   python -m symsweep +experiment=quick transform=rotate_by 'transform.angle=range(0,181,5)' -m
defaults:
  - override /env: billiard
  - override /transform: custom
  - override /hydra/launcher: local

experiment_name: scan_billiard
data:
  # As the quick sweep's: at 5,000 (2,000 test) Holm over 42 cells left the identity control
  # rot0_z and mirror0_z inconclusive (trees 52.2 and 52.3%); training is counted in steps,
  # so 10,000 costs only the (cheap) rollout.
  n_traj: 10000
report:
  closure: true

hydra:
  sweeper:
    params:
      env: billiard
      policy: random
      transform.spec: rot0_z,rot5_z,rot10_z,rot15_z,rot20_z,rot25_z,rot30_z,rot35_z,rot40_z,rot45_z,rot50_z,rot55_z,rot60_z,rot65_z,rot70_z,rot75_z,rot80_z,rot85_z,rot90_z,rot95_z,rot100_z,rot105_z,rot110_z,rot115_z,rot120_z,rot125_z,rot130_z,rot135_z,rot140_z,rot145_z,rot150_z,rot155_z,rot160_z,rot165_z,rot170_z,rot175_z,rot180_z,mirror0_z,mirror45_z,mirror90_z,mirror135_z
