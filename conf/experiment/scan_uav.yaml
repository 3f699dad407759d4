# @package _global_
# The UAV's rotations about the vertical axis scanned from 0 to 180 degrees in steps of 5, the
# four vertical mirror planes at 0, 45, 90 and 135 degrees, and the random rotation about z,
# for the random policy. With no walls, isotropic wind draws and gravity along z, the physics
# says O(2) about z: every angle, and every vertical mirror. (The rl policy's group comes from
# +experiment=uav_wind, whose rows hold rotate_z and the mirrors.)
#   python -m symsweep +experiment=scan_uav -m
defaults:
  - override /env: uav_wind
  - override /policy: random_uav
  - override /transform: custom
  - override /hydra/launcher: local

experiment_name: scan_uav
data:
  n_traj: 5000
  stride: 10              # as +experiment=uav_wind: simulated at 10 Hz, recorded at 1 Hz
report:
  closure: true

hydra:
  sweeper:
    params:
      env: uav_wind
      policy: random_uav
      transform.spec: rot0_z,rot5_z,rot10_z,rot15_z,rot20_z,rot25_z,rot30_z,rot35_z,rot40_z,rot45_z,rot50_z,rot55_z,rot60_z,rot65_z,rot70_z,rot75_z,rot80_z,rot85_z,rot90_z,rot95_z,rot100_z,rot105_z,rot110_z,rot115_z,rot120_z,rot125_z,rot130_z,rot135_z,rot140_z,rot145_z,rot150_z,rot155_z,rot160_z,rot165_z,rot170_z,rot175_z,rot180_z,rotate_z,mirror0_z,mirror45_z,mirror90_z,mirror135_z
