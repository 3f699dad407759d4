# A Minari dataset recorded from MountainCarContinuous-v0, with the schema of
# conf/env/mountain_car.yaml (see there for the physics: the mirror through the valley floor
# x = -pi/6 is a symmetry of the force law, no translation is). Record one with
#   python -m symsweep.data.record_minari --env MountainCarContinuous-v0 --id symsweep/mountain-car-random-v0
# Its Dict-observation twin ({position, velocity}, flattened by key to the same two columns):
#   python -m symsweep.data.record_minari --env MountainCarContinuous-v0 \
#       --id symsweep/mountain-car-dict-random-v0 --dict position=0 velocity=1
defaults:
  - minari
  - _self_
dataset_id: symsweep/mountain-car-random-v0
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
init_support:
  - {field: position, box: {x: [-0.6, -0.4472]}}
