"""What a simulator provides so that one rollout loop serves them all.

A :class:`BatchedSim` steps many independent copies at once with numpy, which is what makes
paper-scale rollouts cheap. The gymnasium wrapper in :mod:`symsweep.envs.gym_wrapper` runs the
very same code with a batch of one, so ``check_env`` and the equivariance tests exercise the
physics that produces the data.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from typing import Any

import numpy as np


class BatchedSim(ABC):
    """A vectorised simulator. State is whatever the subclass likes; columns are named floats."""

    #: names of the state columns, in observation order
    state_columns: tuple[str, ...]
    #: names of the action columns, in action order
    action_columns: tuple[str, ...]
    #: seconds per step, for the ``t`` column
    dt: float
    #: steps per episode
    horizon: int
    action_low: np.ndarray
    action_high: np.ndarray
    #: number of discrete actions, or None for continuous (Box) actions
    discrete_actions: int | None = None
    #: most copies alive at once, or None for no limit
    max_batch: int | None = None

    @abstractmethod
    def reset(self, n: int, rng: np.random.Generator) -> Any:
        """Draw ``n`` initial states."""

    @abstractmethod
    def step(self, state: Any, action: np.ndarray) -> Any:
        """Advance every copy by one step; ``action`` is (n, n_actions)."""

    @abstractmethod
    def observe(self, state: Any) -> np.ndarray:
        """The (n, n_state) observation, columns in :attr:`state_columns` order."""

    def reset_to(self, obs: np.ndarray, rng: np.random.Generator) -> Any:
        """States that observe as the rows of ``obs`` (n, n_state), :attr:`state_columns` order.

        This is what the interventional test modes need (docs/interventions.md): a start the
        data never held, ``g s0``, simulated to see what really happens from it. Hidden
        variables that an observation does not hold (the UAV's gust phases, the thrust) are
        drawn from ``rng``, from their distribution given what is observed, so that
        ``reset_to(observe(reset(n)))`` starts the same distribution of episodes as ``reset``:
        otherwise the identity cell of an interventional sweep would read asymmetric.

        A row the simulator cannot take as given (a ball outside the box, a pusher fingertip
        that disagrees with its joints) is taken as the simulator itself would take it, and
        the state observes differently from the row; the caller reports how often.
        """
        raise NotImplementedError(f"{type(self).__name__} cannot start from given states (no reset_to)")

    @classmethod
    def can_reset_to(cls) -> bool:
        """Whether this class implements :meth:`reset_to` (checked before a sweep starts)."""
        return cls.reset_to is not BatchedSim.reset_to

    def done(self, state: Any) -> np.ndarray:
        """Per-copy termination flags; by default episodes run to the horizon."""
        return np.zeros(self.observe(state).shape[0], dtype=bool)

    # ------------------------------------------------------------------ the task, for training
    # Rollouts for the discriminator need none of this; training a policy (stages/train_policy)
    # and measuring how well it does (symsweep.evaluate) do.

    def reward(self, prev: Any, action: np.ndarray, state: Any) -> np.ndarray:
        """Per-copy reward (n,) of the transition ``prev --action--> state``.

        ``prev`` is the state before :meth:`step`. A simulator that steps its state in place
        (PyBullet) must keep in the state whatever the reward needs from before the step.
        Systems without a task give zero.
        """
        return np.zeros(np.asarray(action).shape[0])

    def episode_metrics(self, state: Any) -> dict[str, np.ndarray]:
        """Per-copy task measures (name -> (n,)) of an episode that ended in ``state``.

        ``symsweep.evaluate`` averages these over episodes: a target-reach rate, a final
        distance. Systems without a task have none.
        """
        return {}

    def reset_some(self, state: Any, idx: np.ndarray, rng: np.random.Generator) -> Any:
        """``state`` with the copies at ``idx`` replaced by fresh initial states.

        A vectorised training env resets each copy when its own episode ends. The default
        serves any dataclass whose array fields all have the batch as first axis; a simulator
        with another kind of state overrides it.
        """
        idx = np.asarray(idx)
        if idx.size == 0:
            return state
        fresh = self.reset(idx.size, rng)
        updates = {}
        for f in dataclasses.fields(state):
            old = getattr(state, f.name)
            new = np.array(old, copy=True)
            new[idx] = getattr(fresh, f.name)
            updates[f.name] = new
        return dataclasses.replace(state, **updates)
