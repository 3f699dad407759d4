"""From a detected group to a policy: canonical observations and symmetry augmentation.

symsweep finds which transforms are symmetries; this package puts them to use (docs/canonical.md).

* :mod:`~symsweep.canonical.groupfile`: ``group.yaml``, the group, its generators as transform
  specs, and the schema they act on; written by ``python -m symsweep.export`` or by hand.
* :mod:`~symsweep.canonical.rule`: the :class:`Canonicaliser`, which finds for every observation
  the group element that brings it to its canonical representative.
* :mod:`~symsweep.canonical.wrappers`: the same as a gymnasium wrapper and an SB3 ``VecEnv``
  wrapper, which map the policy's action back to the env's frame.
* :mod:`~symsweep.canonical.extractor`: the same as an SB3 features extractor.
* :mod:`~symsweep.canonical.augment`: the alternative, transformed copies of every transition
  in an off-policy replay buffer.

Submodules are imported where used, so that reading a group file needs neither SB3 nor torch.
"""
