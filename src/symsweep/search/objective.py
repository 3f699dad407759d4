"""The search's cheap objective: a kernel two-sample distance between τ and g·τ.

Training a discriminator for every candidate the search looks at would cost a cell each; the
search instead scores a candidate g by the maximum mean discrepancy (MMD, Gretton et al., JMLR
2012) between the per-trajectory summaries the trees use (:func:`symsweep.verdicts.
summary_discriminator.summarise`: min, max, mean, std and first value of every fed feature) of
one half of the search's trajectories, A, and of the other half transformed, g·B. A and B are
disjoint, as the cells' two classes are, so a trajectory is never compared with its own image.

Those summaries read extremes along the frame's axes, which is what the trees need and what a
turned frame hides: a billiard recorded 30 degrees off has no wall along x or y. The search
does not know the frame, so it adds, for each fed point and vector field, the trajectory's
support function: its largest projection on ``DIRECTIONS`` unit vectors spread evenly over
the circle (2d) or the sphere (3d). A wall is then seen whichever way the frame is turned.

The objective is a fixed function of g: the halves, the standardisation, the kernel's
bandwidths and every random draw a transform makes (the angle of ``rotate``, per trajectory)
are fixed when it is built, so a minimiser sees a deterministic, piecewise-smooth surface and
two candidates differ only by what g does. It is not a GAN: nothing is trained against g.

The permutation null (labels of the pooled summaries shuffled) gives what the statistic reads
when g is a symmetry; the search proposes a minimum only where it is not above that null's
quantile, and the certificate, on trajectories the search never saw, decides.
"""

from __future__ import annotations

import numpy as np

from symsweep.data.trajectories import Trajectories
from symsweep.schema.fields import Schema
from symsweep.schema.transforms import Transform, parse_transform
from symsweep.util.errors import DataError
from symsweep.util.seeding import rng_for
from symsweep.verdicts.inputs import padded_features
from symsweep.verdicts.summary_discriminator import summarise

#: Kernel bandwidths as multiples of the median distance: a sum of Gaussian kernels is still
#: characteristic, and no single guess of the scale decides what the objective can see.
BANDWIDTHS = (0.5, 1.0, 2.0)
#: Directions of the support-function summaries (per point or vector field).
DIRECTIONS = 24
#: Random Fourier features per bandwidth.
FEATURES = 256


class Halves:
    """The search's trajectories in two disjoint halves, A and B, as standardised summaries:
    what every objective compares, A against g·B, so that a trajectory is never compared with
    its own image. An objective built on it is a fixed function of g (``transformed``)."""

    #: What the objective is called in logs and tables; its value is 0 at a symmetry's level.
    name = ""
    unit = ""

    def __init__(self, trajs: Trajectories, schema: Schema, seed: int) -> None:
        if trajs.n_traj < 20:
            raise DataError(f"the search has {trajs.n_traj} trajectories; it needs at least 20 (search.n_traj)")
        self.schema, self.seed = schema, seed
        order = rng_for(seed, "search", "halves").permutation(trajs.n_traj)
        in_a = np.zeros(trajs.n_traj, dtype=bool)
        in_a[order[: trajs.n_traj // 2]] = True
        keep = list(dict.fromkeys(schema.fed_columns + schema.anchor_columns))
        cols = {c: np.asarray(trajs.columns[c], dtype=np.float64) for c in keep}
        whole = Trajectories(trajs.traj_id, trajs.t, cols)
        self.a, self.b = whole.select(in_a), whole.select(~in_a)
        self.anchor0 = self.b.initial(schema.anchor_columns) if schema.anchor_columns else None
        raw_a, raw_b = self._raw(self.a), self._raw(self.b)
        self.pooled = np.concatenate([raw_a, raw_b])
        self.mean = self.pooled.mean(axis=0)
        std = self.pooled.std(axis=0)
        self.std = np.where(std > 0, std, 1.0)
        self.sa = (raw_a - self.mean) / self.std
        self.evaluations = 0

    @property
    def n_traj(self) -> int:
        return self.a.n_traj + self.b.n_traj

    def _raw(self, trajs: Trajectories) -> np.ndarray:
        x, lengths = padded_features(trajs, self.schema)
        return np.concatenate([summarise(x, lengths).astype(np.float64), support(trajs, self.schema)], axis=1)

    def transformed(self, spec: str | Transform) -> np.ndarray:
        """The standardised summaries of g·B. Every draw g makes comes from the same stream on
        every call (common random numbers), so the objective is a fixed function of g."""
        transform = parse_transform(spec, self.schema) if isinstance(spec, str) else spec
        if transform.is_identity:
            raw = self._raw(self.b)
        else:
            R, off = transform.sample(self.b.n_traj, rng_for(self.seed, "search", "elements"), self.anchor0)
            moved = transform.apply(self.b.columns, R, off, self.b.row_traj, self.schema.acted_fields)
            cols = {c: moved.get(c, v) for c, v in self.b.columns.items()}
            raw = self._raw(Trajectories(self.b.traj_id, self.b.t, cols))
        return (raw - self.mean) / self.std

    def reference(self, alpha: float, n_perm: int) -> tuple[float, float]:
        """The identity's value and the null's ``1 - alpha`` quantile: below it, a value reads as
        what the objective shows between two samples of one distribution (the acceptance line)."""
        raise NotImplementedError

    def p_value(self, spec: str | Transform, n_perm: int = 200) -> float:
        """The objective's own test of "g is a symmetry" (small: the data reject it)."""
        raise NotImplementedError


class SummaryMMD(Halves):
    """MMD² between the summaries of half A and of g applied to half B, for any transform spec g.

    The Gaussian kernels are approximated by random Fourier features (Rahimi & Recht, NIPS
    2007), ``FEATURES`` of them drawn once: MMD² is then the squared distance between the two
    halves' mean features, linear in the number of trajectories, so the search can afford every
    trajectory it has (the argmin's scatter shrinks with them) at every one of its evaluations.
    """

    name, unit = "mmd", "MMD²"

    def __init__(self, trajs: Trajectories, schema: Schema, seed: int) -> None:
        super().__init__(trajs, schema, seed)
        pooled = self.pooled
        sample = pooled[rng_for(seed, "search", "bandwidth").permutation(len(pooled))[:1000]]
        d2 = _sq_dists((sample - self.mean) / self.std, (sample - self.mean) / self.std)
        median = float(np.sqrt(np.median(d2[np.triu_indices(len(sample), 1)])))
        # exp(-|x-y|^2 / (2 s^2)) = E[cos(w.x + c) cos(w.y + c)] * 2, w ~ N(0, 1/s^2), c ~ U(0, 2 pi)
        rng = rng_for(seed, "search", "fourier")
        scales = np.repeat([f * max(median, 1e-6) for f in BANDWIDTHS], FEATURES)
        self.w = rng.normal(size=(pooled.shape[1], len(scales))) / scales
        self.c = rng.uniform(0.0, 2.0 * np.pi, size=len(scales))
        self.fa = self._features(self.sa)

    def _features(self, z: np.ndarray) -> np.ndarray:
        """Random Fourier features of standardised summaries: phi(x).phi(y) ~ the summed kernels."""
        return np.cos(z @ self.w + self.c) * np.sqrt(2.0 * len(BANDWIDTHS) / self.w.shape[1])

    def __call__(self, spec: str | Transform) -> float:
        """MMD² between A and g·B (the squared distance of their mean features): near zero,
        at the level :meth:`null` shows, when g is a symmetry."""
        self.evaluations += 1
        return _mmd(self.fa, self._features(self.transformed(spec)))

    def null(self, spec: str | Transform = "identity", n_perm: int = 200) -> tuple[float, np.ndarray]:
        """The statistic for ``spec`` and its permutation null (the pooled labels shuffled,
        from a fixed stream): what MMD² reads between two samples of one distribution."""
        fb = self._features(self.transformed(spec))
        pooled, na = np.concatenate([self.fa, fb]), len(self.fa)
        rng = rng_for(self.seed, "search", "permutations")
        perms = []
        for _ in range(n_perm):
            order = rng.permutation(len(pooled))
            perms.append(_mmd(pooled[order[:na]], pooled[order[na:]]))
        return _mmd(self.fa, fb), np.array(perms)

    def reference(self, alpha: float, n_perm: int) -> tuple[float, float]:
        stat, perms = self.null("identity", n_perm)
        return stat, float(np.quantile(perms, 1.0 - alpha))

    def p_value(self, spec: str | Transform, n_perm: int = 200) -> float:
        """The permutation p-value of MMD² for ``spec`` (with the +1 that keeps it valid)."""
        stat, perms = self.null(spec, n_perm)
        return float((1 + np.sum(perms >= stat)) / (1 + n_perm))


def directions(dim: int, n: int | None = None) -> np.ndarray:
    """``n`` (default :data:`DIRECTIONS`) unit vectors spread evenly: around the circle, or a
    Fibonacci lattice on the sphere."""
    n = DIRECTIONS if n is None else n
    if dim == 2:
        phi = 2.0 * np.pi * (np.arange(n) + 0.5) / n  # offset, so that no axis is a direction
        return np.stack([np.cos(phi), np.sin(phi)], axis=1)
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (1.0 + 5.0**0.5) * k
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def support(trajs: Trajectories, schema: Schema) -> np.ndarray:
    """(n_traj, fields x DIRECTIONS): each fed point or vector field's largest projection on
    each of :func:`directions` over the trajectory's steps (relative to the frame's origin)."""
    dim = schema.frame.dim
    u = directions(dim)
    out = []
    starts = trajs.offsets[:-1]
    for f in schema.fed_fields:
        if f.kind not in ("point", "vector") or len(f.columns) != dim:
            continue
        xyz = np.stack([np.asarray(trajs.columns[c], dtype=np.float64) for c in f.columns], axis=1)
        if f.kind == "point":
            xyz = xyz - schema.frame.origin_vector
        out.append(np.maximum.reduceat(xyz @ u.T, starts, axis=0))
    return np.concatenate(out, axis=1) if out else np.zeros((trajs.n_traj, 0))


def _mmd(fa: np.ndarray, fb: np.ndarray) -> float:
    d = fa.mean(axis=0) - fb.mean(axis=0)
    return float(d @ d)


def _sq_dists(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    d2 = (x * x).sum(axis=1)[:, None] + (y * y).sum(axis=1)[None, :] - 2.0 * x @ y.T
    return np.maximum(d2, 0.0)
