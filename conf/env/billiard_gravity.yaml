# Billiard with constant gravity along -y: only the x reflection survives.
defaults:
  - billiard
  - _self_
name: billiard_gravity
sim:
  gravity: 1.0
