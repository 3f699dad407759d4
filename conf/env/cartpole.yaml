# gymnasium's CartPole-v1: a discrete-action env whose physics is mirror-symmetric.
# Mirroring x -> -x negates the cart's position and velocity and the pole's angle and rate
# (in a 1d frame these are all `vector`-like), and swaps "push left" (0) with "push right" (1).
# Episodes end when the pole falls, so trajectories have different lengths.
defaults:
  - gymnasium
  - _self_
id: CartPole-v1
name: cartpole
max_steps: 100
schema:
  frame: {dim: 1d, axes: [x], bounds: {x: [-2.4, 2.4]}, anchor: cart}
  fields:
    cart: {kind: point, obs: [0]}
    cart_velocity: {kind: vector, obs: [1]}
    pole_angle: {kind: vector, obs: [2]}
    pole_rate: {kind: vector, obs: [3]}
    push: {kind: discrete, action: [0], permutations: {reflect_x: [1, 0]}, feed: false}
init_support:
  - {field: cart, box: {x: [-0.05, 0.05]}}
