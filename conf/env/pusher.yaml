# The pusher robot (symsweep/Pusher-v0): a planar two-link arm based at the origin pushes a ball
# of random size toward a target, in PyBullet, inside a square pen whose walls are perpendicular
# to x and y. The physics is D4-symmetric (C2, C4, the x, y and diagonal reflections) and
# nothing else: C3, C6, C8, general rotations and translations move the walls or the arm's base.
# As in the paper, transforms act on the arm angles and velocities, the ball position and
# velocity and the target (and the fingertip, a function of the angles); the ball radius is fed
# untransformed; the joint torques are transformed (they flip sign under reflections) but not fed.
name: pusher
sim:
  _target_: symsweep.envs.pusher.PusherSim
  dt: 0.05                # 20 Hz control
  substeps: 10            # PyBullet steps per env step (200 Hz physics)
  horizon: 100            # 5 s episodes; no early end on success
  half_width: 0.3         # pen walls at x, y = +-0.3 m
  link_lengths: [0.12, 0.12]
  max_torque: 1.0         # N m, both joints
  ball_radius: [0.02, 0.04]   # m, uniform per episode; mass ~ r^3
  start_radius: 0.15      # ball and target start uniform in this disc: well inside the arm's
                          # reach (0.255 m), so every ball can be pushed from any side
  ball_damping: 0.9       # the ball keeps 10% of its speed per second: it rolls to a stop
                          # (on felt, say) instead of rattling round the pen for the whole episode
  success_distance: 0.05  # ball within this of the target counts as success
  max_batch: 64           # PyBullet clients alive at once (one per copy)
schema:
  frame:
    dim: 2d
    axes: [x, y]
    # Translations wrap into the pen; the ball's start is what stays inside it.
    bounds: {x: [-0.3, 0.3], y: [-0.3, 0.3]}
    anchor: ball
  fields:
    q1: {kind: angle, columns: [q1]}                  # absolute angle of link 1
    q2: {kind: relative_angle, columns: [q2]}         # elbow, relative to link 1
    dq1: {kind: angular_rate, columns: [dq1]}
    dq2: {kind: angular_rate, columns: [dq2]}
    tip: {kind: point, columns: [tip_x, tip_y]}
    ball: {kind: point, columns: [ball_x, ball_y]}
    ball_vel: {kind: vector, columns: [ball_vx, ball_vy]}
    ball_r: {kind: scalar, columns: [ball_r]}
    target: {kind: point, columns: [target_x, target_y]}
    tau1: {kind: angular_rate, columns: [tau1], feed: false}
    tau2: {kind: angular_rate, columns: [tau2], feed: false}
# Ball and target start uniform in a disc of radius 0.15; matching keeps starts there.
init_support:
  - {field: ball, disc: 0.15}
  - {field: target, disc: 0.15}
