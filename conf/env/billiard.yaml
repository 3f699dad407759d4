# Point masses in a square box [-1, 1]^2 with elastic walls: exactly D4-symmetric.
name: billiard
sim:
  _target_: symsweep.envs.billiard.BilliardSim
  n_balls: 1
  half_width: 1.0
  dt: 0.05
  horizon: 64
  init_radius: 0.5      # starts uniform in this disc: invariant under every rotation/reflection
  speed_std: 0.7
  gravity: 0.0          # along -y when > 0
  mass: 1.0
  max_force: 5.0
schema:
  frame:
    dim: 2d
    axes: [x, y]
    bounds: {x: [-1.0, 1.0], y: [-1.0, 1.0]}
    anchor: pos         # translations wrap so that this field's start stays in bounds
  fields:
    pos: {kind: point, columns: [x0, y0]}
    vel: {kind: vector, columns: [vx0, vy0]}
    force: {kind: vector, columns: [fx0, fy0], feed: false}
# Where initial states live; matched downsampling keeps only trajectories starting here.
init_support:
  - {field: pos, disc: 0.5}
