"""The escnn gspace that builds a group found from verdicts (:mod:`symsweep.groups.algebra`).

escnn is not a dependency: symsweep writes the constructor's name and arguments (in the group
summary and in ``group.yaml``) for a user who builds an equivariant network on the group.
"""

from __future__ import annotations

from fractions import Fraction

from symsweep.groups.algebra import INF, Group
from symsweep.schema.fields import Frame


def _radians(turn: Fraction) -> str:
    """A mirror line's angle as escnn's ``axis`` argument: an expression in np.pi."""
    half = Fraction(turn * 2)  # of pi
    if half == 0:
        return "0.0"
    num, den = half.numerator, half.denominator
    return ("np.pi" if num == 1 else f"{num}*np.pi") + (f"/{den}" if den != 1 else "")


def escnn_gspace(group: Group, frame: Frame, about: str | None = None) -> str:
    """The escnn ``gspaces`` constructor whose group is ``group`` acting on the frame.

    escnn's mirror argument ``axis`` is the mirror line's angle in radians (default pi/2: the
    mirror that negates x, our ``reflect_x``); within a D_N every line k*pi/N from it is
    equivalent, so the default is used whenever the group has that line. In 3d escnn turns
    about z; a frame that turns about another axis needs escnn's ``adjoint`` argument, which
    this names rather than guesses, as for a group about a found direction (``about``). A 1d
    frame has no escnn gspace."""
    if frame.dim == 1:
        return ""
    three = frame.dim == 3
    axis = (about or frame.rotation_axis) if three else "z"
    if three and axis != "z":
        return f"(escnn turns about z; this group turns about {axis}: pass an adjoint)"
    n = -1 if group.n == INF else int(group.n)
    if group.mirror is None:
        if n == 1:
            return "trivialOnR3()" if three else "trivialOnR2()"
        return f"rot2dOnR3(n={n})" if three else f"rot2dOnR2(N={n})"
    lines = [Fraction(1, 4)] if n == -1 else [(group.mirror + Fraction(k, 2 * n)) % Fraction(1, 2) for k in range(n)]
    line = Fraction(1, 4) if Fraction(1, 4) in lines or n == -1 else min(lines)
    axis = "" if line == Fraction(1, 4) else f"axis={_radians(line)}"
    if n == 1:
        return f"mirOnR3({axis})" if three else f"flip2dOnR2({axis})"
    args = ", ".join(a for a in (f"n={n}" if three else f"N={n}", axis) if a)
    return f"conicalOnR3({args})" if three else f"flipRot2dOnR2({args})"
