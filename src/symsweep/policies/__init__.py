"""Policies map a batch of observations to a batch of actions."""

from symsweep.policies.base import Policy
from symsweep.policies.random import GaussianPolicy

__all__ = ["GaussianPolicy", "Policy"]
