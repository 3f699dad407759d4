"""The typed inputs of the stages: what a cell's config resolves to, once, at the edge.

Hydra hands a job one big ``DictConfig``. If that travelled down the pipeline, every stage
would re-derive what it needs (the schema, the simulator, the keys) from the raw tree and
reach back up through the layers to do it. Instead the edge (the Hydra job, the DVC entry
points, the command lines) calls :func:`symsweep.sweep.systems.resolve_cell` once, and each stage
takes exactly the spec it uses. Specs are frozen: a stage cannot change what another sees.

Simulators and policies travel as factories, not objects: a factory is a ``functools.partial``
over a plain config, so it pickles by reference and every worker process builds its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from symsweep.envs.base import BatchedSim
from symsweep.policies.base import Policy
from symsweep.schema.fields import Schema
from symsweep.schema.transforms import Transform
from symsweep.verdicts.discriminator import DiscriminatorConfig
from symsweep.verdicts.summary_discriminator import TreesConfig


@dataclass(frozen=True)
class System:
    """An environment and a policy, as factories any process can call."""

    env_name: str
    policy_name: str
    make_sim: Callable[[], BatchedSim]
    make_policy: Callable[[BatchedSim], Policy]
    #: a hash of the two configs: equal keys build equal simulator and policy pairs
    key: str


@dataclass(frozen=True)
class RolloutSpec:
    """A simulated rollout: everything that decides its trajectories, and where they go."""

    system: System
    schema: Schema  # the env's full schema, recorded in the file's metadata
    n_traj: int
    seed: int
    batch: int  # at most this many copies per simulator batch; each batch has its own stream
    stride: int  # record every k-th step
    workers: int  # processes sharing the batches (the file is the same for any number)
    key: str
    path: Path


@dataclass(frozen=True)
class DatasetSpec:
    """Trajectories recorded elsewhere, to be validated and imported into symsweep's layout."""

    env_name: str
    policy_name: str
    files: tuple[Path, ...]
    schema: Schema
    t_column: str | None
    id_column: str
    seed: int
    key: str
    path: Path


@dataclass(frozen=True)
class MinariSpec:
    """A local Minari dataset, to be read through Minari's API into symsweep's layout
    (``stages/import_minari``): every observation and action column, so that a dataset whose
    environment can be recovered can also be re-simulated."""

    env_name: str
    policy_name: str
    dataset_id: str
    schema: Schema
    seed: int
    key: str  # covers the content of every file of the dataset
    path: Path
    digest: str = ""  # a hash of the dataset's files alone: the MLflow dataset input's digest


#: Where a cell's trajectories come from.
Source = RolloutSpec | DatasetSpec | MinariSpec


#: The test modes (config group ``test``; docs/interventions.md): compare ``g tau`` with
#: ``tau`` as recorded, or re-simulate from ``g s0`` with the policy in the loop, or replaying
#: the transformed actions open loop.
OBSERVATIONAL, INTERVENTIONAL, REPLAY = "observational", "interventional", "replay"
MODES = (OBSERVATIONAL, INTERVENTIONAL, REPLAY)


@dataclass(frozen=True)
class InterventionSpec:
    """How an interventional test mode re-simulates (``stages/intervene``): from transformed
    starts with the policy in the loop (``interventional``), or replaying the transformed
    actions open loop (``replay``)."""

    mode: str  # interventional | replay
    system: System
    stride: int  # as the rollout recorded: a recorded action is held this many steps
    batch: int  # at most this many copies per simulator batch


@dataclass(frozen=True)
class LabelSpec:
    """One transform's labelled dataset: split, label half of each split, transform that half
    (observational), or re-simulate one half from transformed starts (``intervention``)."""

    transform: Transform
    schema: Schema  # as fed for this policy
    seed: int
    splits: dict[str, float]
    key: str
    path: Path
    intervention: InterventionSpec | None = None  # None: the observational test


@dataclass(frozen=True)
class VerdictSpec:
    """How a test's count of correct predictions becomes a verdict (see ``symsweep.verdicts.rule``)."""

    margin: float = 0.05
    alpha: float = 0.01
    confidence: float = 0.95
    tail_fraction: float = 0.01  # the tail statistic counts the top 1% of test scores


@dataclass(frozen=True)
class SensitivitySpec:
    """The planted-violation control (``stages/sensitivity``): a cell is called symmetric only
    if the same pipeline, on this dataset's identity labelling with a fraction rho of the
    transformed class made impossible, detects rho <= ``required``."""

    enabled: bool
    rarities: tuple[float, ...]  # tried smallest first, until one is detected
    required: float
    labels: LabelSpec | None  # the identity labelling of the cell's source (None: disabled)
    directory: Path  # where each dataset's result is cached


@dataclass(frozen=True)
class TestSpec:
    """The discriminator and the tests run on one labelled dataset."""

    __test__ = False  # not a pytest class, whatever its name

    discriminator: DiscriminatorConfig
    verdict: VerdictSpec
    initial_state: bool  # also run the initial-state control
    seed: int
    #: observational, interventional or replay: only an observational test can be confounded
    #: (in the others both classes start from g applied to the starts)
    mode: str = OBSERVATIONAL
    trees: TreesConfig = field(default_factory=TreesConfig)  # the second discriminator
    #: where initial-state controls are cached by content (stages/discriminate); None: not cached
    control_cache: Path | None = None
    #: cross-fitting (``data.folds``): 1 is the single split; K > 1 scores folds 1..K-1, each by
    #: a model trained on the folds before it (stages/discriminate); ``AUTO_FOLDS`` (0): chosen
    #: by the dataset's size (:func:`with_folds`)
    folds: int = 1
    #: the share of each fold's training folds carved out for early stopping (val / (train + val))
    fold_val: float = 1 / 6
    #: the share of the level this size of the cell may spend (``data.max_traj``: sweep/looks):
    #: every p-value is divided by it (weighted Bonferroni over the planned sizes); 1: one size
    look_share: float = 1.0


@dataclass(frozen=True)
class CellSpec:
    """One sweep cell (env x policy x transform x seed), resolved."""

    env_name: str
    policy_name: str
    transform: str
    seed: int
    source: Source
    labels: LabelSpec
    test: TestSpec
    sensitivity: SensitivitySpec
    matching: str  # off | auto | on
    init_support: tuple[dict[str, Any], ...]
    key: str  # a hash of everything that decides the result: reruns look cells up by it
    matched_key: str
    pool_key: str  # the key without the seed: cells sharing it are repeats the report may pool
    #: the cell's interventional labelling, for its ``@intervened`` re-run when it reads
    #: confounded: None where it gets none (the env cannot restart from given states, the cell
    #: is not observational, or ``control.intervene=off``), and matching is then its re-run
    intervened: LabelSpec | None = None
    intervened_key: str = ""
    params: dict[str, Any] = field(default_factory=dict)  # what the cell's MLflow run records
    config_yaml: str = ""  # the resolved config, stored with the run
    #: the same cell at each larger planned size (``data.max_traj``), tested in turn while it
    #: stays inconclusive or underpowered (sweep/looks); empty for datasets, which stay as given
    looks: tuple[CellSpec, ...] = ()


@dataclass(frozen=True)
class PretrainSpec:
    """Behaviour cloning before RL (``stages/pretrain``): the demonstrator and the fit."""

    make_expert: Callable[[BatchedSim], Policy]
    episodes: int
    exec_noise: float  # std of the Gaussian noise on the executed (not the recorded) actions
    epochs: int
    batch_size: int
    lr: float
    value_weight: float
    log_std: float  # the exploration noise PPO starts from


@dataclass(frozen=True)
class TrainSpec:
    """A training recipe (``conf/train/<name>.yaml``), resolved: what to train and where it goes."""

    name: str
    make_sim: Callable[[], BatchedSim]
    algo: str
    policy: str  # the SB3 policy class, e.g. MlpPolicy
    hyperparams: dict[str, Any]  # the algorithm's keyword arguments, as configured
    n_envs: int
    normalize_obs: bool
    normalize_reward: bool
    total_timesteps: int
    max_minutes: float
    log_every: int
    seed: int
    num_threads: int
    force: bool  # retrain even when the policy file matches the recipe
    pretrain: PretrainSpec | None
    out: Path  # the policy's .zip
    key: str  # a hash of the recipe and the simulator: an unchanged recipe is not retrained
    canonical: Path | None = None  # a group file: train in its canonical frame (docs/canonical.md)


#: ``data.folds: auto``, as a TestSpec holds it until the dataset's size is known.
AUTO_FOLDS = 0
#: What ``auto`` picks: chained 3-fold cross-fitting below ``SINGLE_SPLIT_FROM`` trajectories,
#: the single split from there on. Cross-fitting tests on 2/3 of the trajectories where the
#: single split tests on 2/5, at twice the trainings; at 10,000 the single split already decides
#: every cell of the quick and pusher sweeps, while at 2,000 it left 4 of the quick sweep's 5
#: symmetric cells inconclusive (docs/verdicts.md#cross-fitting).
CROSS_FIT_FOLDS = 3
SINGLE_SPLIT_FROM = 5000


def with_folds(spec: TestSpec, n_traj: int) -> TestSpec:
    """``spec`` with ``data.folds: auto`` resolved for a dataset of ``n_traj`` trajectories."""
    if spec.folds != AUTO_FOLDS:
        return spec
    return replace(spec, folds=CROSS_FIT_FOLDS if n_traj < SINGLE_SPLIT_FROM else 1)
