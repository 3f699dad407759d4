# gymnasium's Pendulum-v1, by its ID: a pole swinging about a fixed pivot under gravity, with a
# torque. Its observation is (cos θ, sin θ, θ̇) with θ = 0 upright, so the frame's x is "up" and
# the pole is an angle in the plane. Gravity breaks every rotation; the one mirror that keeps
# it is the vertical line (θ -> -θ, θ̇ -> -θ̇, torque -> -torque): reflect_y, the line at 0°.
# Its starts (θ uniform on the circle, θ̇ uniform in [-1, 1]) are alike under every element.
defaults:
  - gymnasium
  - _self_
id: Pendulum-v1
name: pendulum
max_steps: 50
schema:
  frame: {dim: 2d, axes: [x, y]}
  fields:
    pole: {kind: angle, obs: [0, 1], encoding: cossin}
    pole_rate: {kind: angular_rate, obs: [2]}
    torque: {kind: angular_rate, action: [0], feed: false}
