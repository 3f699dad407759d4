# The UAV in wind (symsweep/UAVWind-v0): NED frame, x north, y east, z down; gravity along +z.
# As in the paper, transforms act on position, velocity, wind and the targets; battery,
# temperature and payload are fed untransformed; orientation and angular velocity are left out
# (use env=uav_wind_full to feed them, which rules out rotations about x or y: the yaw angle
# about z has no image under them).
name: uav_wind
sim:
  _target_: symsweep.envs.uav_wind.UAVWindSim
  dt: 0.1
  substeps: 1
  horizon: 800            # an upper bound: the battery (~60 s) or the ground ends episodes
  zone_half_width: 250.0
  start_radius: 250.0     # starts uniform in this disc: invariant under every z rotation
  altitude: [20.0, 200.0]
schema:
  frame:
    dim: 3d
    axes: [x, y, z]
    rotation_axis: z
    # Translations wrap into the zone, and into the start-altitude band for z.
    bounds: {x: [-250.0, 250.0], y: [-250.0, 250.0], z: [-200.0, -20.0]}
    anchor: pos
  fields:
    pos: {kind: point, columns: [x, y, z]}
    vel: {kind: vector, columns: [vx, vy, vz]}
    wind: {kind: vector, columns: [wind_x, wind_y, wind_z]}
    target1: {kind: point, columns: [t1_x, t1_y, t1_z]}
    target2: {kind: point, columns: [t2_x, t2_y, t2_z]}
    temperature: {kind: scalar, columns: [temperature]}
    payload: {kind: scalar, columns: [payload]}
    battery: {kind: scalar, columns: [battery]}
    cmd_vel: {kind: vector, columns: [cmd_vx, cmd_vy, cmd_vz], feed: false}
    cmd_yaw_rate: {kind: angular_rate, columns: [cmd_yaw_rate], feed: false}
# Starts are uniform in a disc at altitudes in [20, 200] m; matching keeps starts there.
init_support:
  - {field: pos, disc: 250.0}
  - {field: pos, box: {z: [-200.0, -20.0]}}
