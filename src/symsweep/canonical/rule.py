"""The canonical rule: for every observation, the group element that brings it to a canonical
representative, and the group's action on observation and action columns.

A policy fed ``canon(s) = g(s) s`` sees the same input for ``s`` and every ``h s`` (h in the
group), so it is invariant by construction; acting in the canonical frame and mapping its
action back with ``g(s)^-1`` makes the closed loop equivariant (docs/canonical.md).

**The rule.** A *reference* (a field, or the difference ``a-b`` of two point fields) gives each
observation an in-plane vector ``u`` about the frame's rotation axis (an angle field: its unit
vector). Its angle ``psi`` is measured from the group's first mirror line (from the first
in-plane axis if the group has no mirrors, or is O(2), where every line is one). Then:

* C_N: rotate by the multiple of 2 pi / N that brings ``psi`` into [-pi/N, pi/N);
* D_N: the same, then mirror across that line if ``psi`` is still negative: ``psi`` ends in the
  fundamental wedge [0, pi/N];
* SO(2): rotate by ``-psi``: ``u`` ends on the line;
* O(2): the same, then mirror across the line if the next reference's component across the
  line is negative (the first reference is now on the line, so it cannot decide).

The references are tried in order, per row: a row whose first reference is the zero vector
(a ball exactly at the origin) is decided by the next one, and a row with none left gets the
identity. The default references are the schema's angle fields about the rotation axis, then
its anchor, then its other point and vector fields.

**Seams.** The element jumps where ``psi`` crosses a sector's edge (C_N: psi = pi/N + k 2pi/N;
D_N also at every mirror line), where ``u`` passes through zero, and for O(2) where the second
reference crosses the line. There a policy's input jumps too (docs/canonical.md). Exactly on a
seam both sides are canonical; the rule picks one deterministically (the lower edge of each
interval), so canon(g s) = canon(s) holds off a set of measure zero.

**Actions.** Discrete (permuted) fields are not supported here. Continuous action fields are
acted on by the element's inverse. A box of actions is not invariant under every element (a
square under C8 or SO(2)), and the env clips what leaves it, which no rotation undoes: so when
the group does not keep the box, the in-plane part of each vector action field is first limited
to the largest disc inside the box, the largest set every element keeps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from symsweep.canonical.groupfile import GroupFile
from symsweep.groups.algebra import INF
from symsweep.schema.fields import ANGLE_KINDS, PLANE_AXES, Field
from symsweep.util.errors import ConfigError

#: Below this in-plane length a reference decides nothing, and the next one is used.
TOL = 1e-12


def _snap(x: np.ndarray) -> np.ndarray:
    """cos/sin of quarter turns exactly: cos(pi/2) is 6e-17 in floating point, and a quarter
    turn that swaps and negates coordinates exactly keeps C4-canonical states bit-for-bit."""
    x = np.where(np.abs(x) < 1e-15, 0.0, x)
    return np.where(np.abs(np.abs(x) - 1.0) < 1e-15, np.sign(x), x)


class Canonicaliser:
    """The group of a :class:`GroupFile` acting on named observation and action columns.

    ``obs_columns`` and ``action_columns`` name the env's columns in order (a
    :class:`~symsweep.envs.base.BatchedSim`'s ``state_columns`` and ``action_columns``). Every
    schema field must lie wholly in one of them or in neither; columns no field names are taken
    as invariant scalars (the UAV's reached-flags), and :attr:`invariant_columns` lists them.
    """

    def __init__(self, gf: GroupFile, obs_columns: Sequence[str], action_columns: Sequence[str] = ()) -> None:
        self.gf, self.schema, self.group = gf, gf.schema, gf.group
        frame = self.schema.frame
        if frame.dim == 1:
            raise ConfigError("canonical: a 1d frame has only the mirror; canonicalise by the sign of the anchor instead")
        self.dim = frame.dim
        self.plane = (0, 1) if frame.dim == 2 else PLANE_AXES[frame.axis_index(frame.rotation_axis)]
        self.obs_columns, self.action_columns = tuple(obs_columns), tuple(action_columns)
        self.obs_fields = self._fields_in(self.obs_columns, "observation")
        self.action_fields = self._fields_in(self.action_columns, "action")
        named = {c for f in self.obs_fields for c in f.columns}
        self.invariant_columns = tuple(c for c in self.obs_columns if c not in named)
        self.references = self._references(gf.reference or self._default_references())
        # The line psi is measured from: a finite group's first mirror line; in O(2) every line
        # is a mirror line, and the first axis is the one a reader expects.
        m = self.group.mirror
        self.line = 2 * math.pi * float(m) if m is not None and self.group.n != INF else 0.0
        self._keeps: dict[tuple[bytes, bytes], bool] = {}  # keeps_box, per action box

    # ------------------------------------------------------------------ construction checks

    def _fields_in(self, columns: tuple[str, ...], what: str) -> tuple[Field, ...]:
        out = []
        for f in self.schema.fields:
            inside = [c in columns for c in f.columns]
            if any(inside) and not all(inside):
                raise ConfigError(f"canonical: schema field {f.name!r} has columns {list(f.columns)}, only some of "
                                  f"which are {what} columns")
            if all(inside):
                if f.kind == "discrete":
                    raise ConfigError(f"canonical: field {f.name!r} is discrete; permuted actions are not supported "
                                      "by the canonical forms yet")
                if f.kind in ("angle", "relative_angle", "angular_rate") and self._about(f) != self.plane:
                    raise ConfigError(f"canonical: field {f.name!r} is an {f.kind} about {f.about}, which the group "
                                      f"about {self.schema.frame.rotation_axis} moves out of itself")
                out.append(f)
        return tuple(out)

    def _about(self, f: Field) -> tuple[int, int]:
        if self.dim == 2:
            return (0, 1)
        return PLANE_AXES[self.schema.frame.axis_index(f.about or self.schema.frame.rotation_axis)]

    def _default_references(self) -> list[str]:
        angles = [f.name for f in self.obs_fields if f.kind == "angle"]
        anchor = [self.schema.frame.anchor] if self.schema.frame.anchor in [f.name for f in self.obs_fields] else []
        rest = [f.name for f in self.obs_fields if f.kind in ("point", "vector") and f.name not in anchor]
        refs = angles + anchor + rest
        if not refs:
            raise ConfigError("canonical: the schema has no angle, point or vector field among the observation "
                              "columns, so no observation can be turned into a canonical one")
        return refs

    def _references(self, names: Sequence[str]) -> tuple[tuple[Field, Field | None], ...]:
        by_name = {f.name: f for f in self.obs_fields}
        out = []
        for i, text in enumerate(names):
            a, sep, b = (part.strip() for part in str(text).partition("-"))
            loc = f"{self.gf.where}: reference[{i}] ({text!r})"
            for name in (a, b) if sep else (a,):
                if name not in by_name:
                    raise ConfigError(f"{loc}: {name!r} is not an observation field; fields are {sorted(by_name)}")
            fa, fb = by_name[a], by_name[b] if sep else None
            if fb is not None and not (fa.kind == fb.kind == "point"):
                raise ConfigError(f"{loc}: a difference a-b needs two point fields")
            if fb is None and fa.kind not in ("point", "vector", "angle"):
                raise ConfigError(f"{loc}: a reference must be an angle, point or vector field, not {fa.kind}")
            out.append((fa, fb))
        return tuple(out)

    # ------------------------------------------------------------------ matrices

    def _embed(self, block: np.ndarray) -> np.ndarray:
        """(n, 2, 2) in-plane blocks as (n, d, d) elements that keep the rotation axis."""
        n = block.shape[0]
        G = np.broadcast_to(np.eye(self.dim), (n, self.dim, self.dim)).copy()
        i, j = self.plane
        G[:, i, i], G[:, i, j], G[:, j, i], G[:, j, j] = block[:, 0, 0], block[:, 0, 1], block[:, 1, 0], block[:, 1, 1]
        return G

    def rotations(self, theta: np.ndarray) -> np.ndarray:
        c, s = _snap(np.cos(theta)), _snap(np.sin(theta))
        return self._embed(np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2))

    def mirrors(self, line: np.ndarray) -> np.ndarray:
        """Mirrors across the in-plane lines at angles ``line`` (radians from the first axis)."""
        c, s = _snap(np.cos(2 * line)), _snap(np.sin(2 * line))
        return self._embed(np.stack([np.stack([c, s], -1), np.stack([s, -c], -1)], -2))

    def elements(self) -> np.ndarray:
        """Every element of a finite group, as (order, d, d); rotations first, then mirrors."""
        if self.group.n == INF:
            raise ConfigError(f"{self.group.name} is infinite: use sample(n, rng) for its elements")
        out = []
        for kind, turn in self.group.elements():
            angle = 2 * math.pi * float(turn)
            out.append(self.rotations(np.array([angle]))[0] if kind == "rotation" else self.mirrors(np.array([angle]))[0])
        return np.stack(out)

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` elements drawn uniformly from the group (Haar measure for SO(2) and O(2))."""
        if self.group.n != INF:
            return self.elements()[rng.integers(0, int(self.group.order), size=n)]
        G = self.rotations(rng.uniform(-math.pi, math.pi, size=n))
        if self.group.mirror is not None:
            flip = rng.uniform(size=n) < 0.5
            G[flip] = np.einsum("ij,njk->nik", self.mirrors(np.array([self.line]))[0], G[flip])
        return G

    # ------------------------------------------------------------------ the rule

    def _reference_vectors(self, obs: np.ndarray) -> np.ndarray:
        """(n, r, 2): each reference's in-plane vector, per row."""
        idx = {c: k for k, c in enumerate(self.obs_columns)}
        i, j = self.plane
        o = self.schema.frame.origin_vector
        out = []
        for fa, fb in self.references:
            cols = obs[:, [idx[c] for c in fa.columns]]
            if fa.kind in ANGLE_KINDS:
                u = cols if fa.encoding == "cossin" else np.stack([np.cos(cols[:, 0]), np.sin(cols[:, 0])], -1)
            else:
                v = cols - (o if fa.kind == "point" and fb is None else 0.0)
                if fb is not None:
                    v = v - obs[:, [idx[c] for c in fb.columns]]
                u = v[:, [i, j]]
            out.append(u)
        return np.stack(out, axis=1)

    def find(self, obs: np.ndarray) -> np.ndarray:
        """The element (n, d, d) that brings each row of ``obs`` (n, n_obs) to its canonical form."""
        obs = np.asarray(obs, dtype=np.float64).reshape(-1, len(self.obs_columns))
        n = obs.shape[0]
        refs = self._reference_vectors(obs)
        live = np.hypot(refs[..., 0], refs[..., 1]) > TOL
        first = np.argmax(live, axis=1)
        none = ~live.any(axis=1)
        u = refs[np.arange(n), first]
        psi = np.arctan2(u[:, 1], u[:, 0]) - self.line
        g = self.group
        mirror = np.zeros(n, dtype=bool)
        if g.n == INF:
            turn = -psi
            if g.mirror is not None:
                mirror = self._second_reference_below(refs, first, turn)
        else:
            N = int(g.n)
            k = np.floor((psi + math.pi / N) / (2 * math.pi / N))
            rest = psi - k * (2 * math.pi / N)
            turn = -np.mod(k, N) * (2 * math.pi / N)
            if g.mirror is not None:
                mirror = rest < 0.0
        turn = np.where(none, 0.0, turn)
        mirror &= ~none
        G = self.rotations(turn)
        if mirror.any():
            G[mirror] = np.einsum("ij,njk->nik", self.mirrors(np.array([self.line]))[0], G[mirror])
        return G

    def _second_reference_below(self, refs: np.ndarray, first: np.ndarray, turn: np.ndarray) -> np.ndarray:
        """O(2)'s mirror choice: after the turn, is the next deciding reference below the line?

        A vector (x, y) turned by ``turn`` has the component x sin(turn - L) + y cos(turn - L)
        across the line at angle L."""
        x, y = refs[..., 0], refs[..., 1]
        across = x * np.sin(turn - self.line)[:, None] + y * np.cos(turn - self.line)[:, None]
        after = np.arange(refs.shape[1])[None, :] > first[:, None]
        usable = after & (np.abs(across) > TOL)
        pick = np.argmax(usable, axis=1)
        value = across[np.arange(refs.shape[0]), pick]
        return usable.any(axis=1) & (value < 0.0)

    # ------------------------------------------------------------------ acting

    def act(self, G: np.ndarray, x: np.ndarray, which: str = "obs") -> np.ndarray:
        """Rows of ``x`` (observations, or actions with ``which="action"``) acted on by ``G``."""
        columns, fields = ((self.obs_columns, self.obs_fields) if which == "obs"
                           else (self.action_columns, self.action_fields))
        x = np.asarray(x, dtype=np.float64).reshape(-1, len(columns))
        cols = {c: x[:, k] for k, c in enumerate(columns)}
        n = x.shape[0]
        moved = self.schema.apply(cols, np.asarray(G, dtype=np.float64), np.zeros((n, self.dim)), np.arange(n),
                                  fields, dtype=np.float64)
        return np.stack([moved[c] for c in columns], axis=1) if columns else x

    def canonicalise(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(canon(obs), G)``: the canonical rows and the elements that made them."""
        G = self.find(obs)
        return self.act(G, obs), G

    def keeps_box(self, low: np.ndarray, high: np.ndarray, rng: np.random.Generator | None = None) -> bool:
        """Whether every element maps every corner of the action box into it (sampled when infinite)."""
        low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        k = len(self.action_columns)
        if k == 0 or k > 12:
            return k == 0
        corners = np.array(np.meshgrid(*[(lo, hi) for lo, hi in zip(low, high, strict=True)])).reshape(k, -1).T
        G = self.elements() if self.group.n != INF else self.sample(64, rng or np.random.default_rng(0))
        for g in G:
            moved = self.act(np.broadcast_to(g, (len(corners), self.dim, self.dim)), corners, "action")
            if np.any(moved > high + 1e-9) or np.any(moved < low - 1e-9):
                return False
        return True

    def to_env(self, G: np.ndarray, a: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """The env's actions for canonical-frame actions ``a`` of states canonicalised by ``G``:
        clipped to the box, limited to its invariant part when the group does not keep the box,
        and acted on by ``G^-1``. This is the one place every canonical form maps actions."""
        a = np.clip(np.asarray(a, dtype=np.float64).reshape(-1, len(self.action_columns)), low, high)
        key = (np.asarray(low, np.float64).tobytes(), np.asarray(high, np.float64).tobytes())
        if key not in self._keeps:
            self._keeps[key] = self.keeps_box(low, high)
        if not self._keeps[key]:
            a = self.limit_to_invariant(a, np.asarray(high, np.float64))
        return self.act(inverse(G), a, "action")

    def limit_to_invariant(self, a: np.ndarray, high: np.ndarray) -> np.ndarray:
        """``a`` with each vector action field's in-plane part limited to the largest disc inside
        the box (radius: the smaller of its two in-plane highs), so that no element moves it out."""
        a = np.array(a, dtype=np.float64, copy=True)
        idx = {c: k for k, c in enumerate(self.action_columns)}
        i, j = self.plane
        for f in self.action_fields:
            if f.kind not in ("vector", "point"):
                continue
            ci, cj = idx[f.columns[i]], idx[f.columns[j]]
            radius = min(float(high[ci]), float(high[cj]))
            norm = np.hypot(a[:, ci], a[:, cj])
            scale = np.where(norm > radius, radius / np.maximum(norm, 1e-300), 1.0)
            a[:, ci] *= scale
            a[:, cj] *= scale
        return a


def inverse(G: np.ndarray) -> np.ndarray:
    """The inverse of orthogonal elements: their transpose."""
    return np.swapaxes(G, -1, -2)
