# The README's worked example: gymnasium's MountainCarContinuous-v0, by ID, with a schema.
# The hill is y = sin(3x), so gravity's pull -0.0025 cos(3x) is odd about the valley floor
# x = -pi/6: mirroring through the valley is a symmetry of the force law. The frame's origin
# is put there, so reflect_x mirrors through the valley rather than through x = 0.
defaults:
  - gymnasium
  - _self_
id: MountainCarContinuous-v0
name: mountain_car
max_steps: 100
schema:
  frame:
    dim: 1d
    axes: [x]
    origin: {x: -0.5235987755982988}    # -pi/6, the valley floor
    bounds: {x: [-1.2, 0.6]}            # the track, for wrapped translations
    anchor: position
  fields:
    position: {kind: point, obs: [0]}
    velocity: {kind: vector, obs: [1]}
    force: {kind: vector, action: [0], feed: false}
# Starts are uniform on [-0.6, -0.4]; mirrored through the valley they cover
# [-0.647, -0.447]. Matching keeps the overlap, where both are uniform.
init_support:
  - {field: position, box: {x: [-0.6, -0.4472]}}
