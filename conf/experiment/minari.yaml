# @package _global_
# Two Minari datasets in one multirun: MountainCarContinuous-v0 under the random policy, one
# recorded with Box observations and one with Dict observations (docs/bring-your-own.md#minari-datasets).
#   python -m symsweep.data.record_minari --env MountainCarContinuous-v0 --id symsweep/mountain-car-random-v0
#   python -m symsweep.data.record_minari --env MountainCarContinuous-v0 \
#       --id symsweep/mountain-car-dict-random-v0 --dict position=0 velocity=1
#   python -m symsweep +experiment=minari -m
# and, re-simulating from the transformed starts in the datasets' recovered env:
#   python -m symsweep +experiment=minari test=interventional policy=random -m
defaults:
  - override /env: minari_mountain_car
  - override /hydra/launcher: local

experiment_name: minari

hydra:
  sweeper:
    params:
      env.dataset_id: symsweep/mountain-car-random-v0,symsweep/mountain-car-dict-random-v0
      policy: recorded
      transform: identity,reflect_x,translate_x
