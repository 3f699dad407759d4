# The billiard recorded by a camera turned by 30 degrees: the same D4 physics, but its mirror
# lines lie at 30 + k*45 degrees in the data, so none of reflect_x, reflect_y, mirror45 is one.
# What `python -m symsweep.search +experiment=search_billiard_turned` must find (docs/search.md).
defaults:
  - billiard
  - _self_
name: billiard_turned
sim:
  frame_deg: 30.0
