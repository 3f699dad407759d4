# The UAV's group for the canonical policy (conf/train/uav_rl_canonical.yaml): O(2) about z, the
# group the random policy's sweep finds (rotate_z, reflect_x and reflect_y symmetric). Checked in
# so that training works from a fresh clone; `python -m symsweep.export <experiment> --env uav_wind
# --policy random` writes the same group from a sweep. The schema is uav_wind_full's: a policy
# reads the whole observation, so the thrust axis, yaw and angular velocity must turn with it.
# The references put target 1 dead ahead (+x) and target 2 on the +y side (docs/canonical.md).
symsweep_group: 1
group: {name: O(2), order: inf, escnn: conicalOnR3(n=-1)}
generators: [rotate_z, reflect_x]
reference: [target1-pos, target2-pos]
schema:
  frame:
    dim: 3d
    axes: [x, y, z]
    rotation_axis: z
    bounds:
      x: [-250.0, 250.0]
      y: [-250.0, 250.0]
      z: [-200.0, -20.0]
    anchor: pos
  fields:
    pos:
      kind: point
      columns: [x, y, z]
    vel:
      kind: vector
      columns: [vx, vy, vz]
    wind:
      kind: vector
      columns: [wind_x, wind_y, wind_z]
    target1:
      kind: point
      columns: [t1_x, t1_y, t1_z]
    target2:
      kind: point
      columns: [t2_x, t2_y, t2_z]
    temperature:
      kind: scalar
      columns: [temperature]
    payload:
      kind: scalar
      columns: [payload]
    battery:
      kind: scalar
      columns: [battery]
    cmd_vel:
      kind: vector
      columns: [cmd_vx, cmd_vy, cmd_vz]
      feed: false
    cmd_yaw_rate:
      kind: angular_rate
      columns: [cmd_yaw_rate]
      feed: false
    thrust_dir:
      kind: vector
      columns: [dx, dy, dz]
    omega:
      kind: axial
      columns: [wx, wy, wz]
    yaw:
      kind: angle
      columns: [yaw]
      about: z
source: {env: uav_wind, policy: random, note: 'the random policy''s group (README: rotate_z, reflect_x and reflect_y
    symmetric); written by hand so that training needs no sweep'}
