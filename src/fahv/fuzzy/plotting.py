"""Figures of interval type-2 fuzzy systems: footprints of uncertainty and the output surface.

:func:`plot_sets` draws the upper and lower membership functions of an input's sets with the
footprint of uncertainty (FOU) between them shaded; :func:`plot_surface` draws the output
``y = theta^T phi(x)`` of equation (17) over one or two inputs with its type-reduced band
``[y_l, y_r]``. Both use matplotlib (imported when called) and return the axes they drew on.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

__all__ = ["plot_sets", "plot_surface"]


def _input_of(system_or_input, which):
    from fahv.fuzzy.system import IT2FLS, InputVariable
    if isinstance(system_or_input, InputVariable):
        return system_or_input
    if isinstance(system_or_input, IT2FLS):
        names = system_or_input.input_names
        if isinstance(which, str):
            if which not in names:
                raise ValueError(f"no input {which!r}; inputs: {list(names)}")
            return system_or_input.inputs[names.index(which)]
        if not 0 <= int(which) < len(names):
            raise ValueError(f"input index {which} out of range 0..{len(names) - 1}")
        return system_or_input.inputs[int(which)]
    raise ValueError(f"expected an IT2FLS or an InputVariable, got {type(system_or_input).__name__}")


def _range_of(v, pad: float = 0.0) -> tuple[float, float]:
    if v.bounds is not None:
        lo, hi = v.bounds
    else:
        spans = [s.span() for s in v.sets]
        lo, hi = min(a for a, _ in spans), max(b for _, b in spans)
    m = pad * (hi - lo)
    return lo - m, hi + m


def plot_sets(system_or_input, which: int | str = 0, ax=None, x=None, n: int = 601):
    """Upper MF (solid), lower MF (dashed) and FOU (shaded) of every set of one input.

    Parameters
    ----------
    system_or_input : IT2FLS or InputVariable
        The system (then ``which`` selects the input) or one input.
    which : int or str
        Index or name of the input of a system.
    ax : matplotlib Axes, optional
        Axes to draw on (default a new figure).
    x : array_like, optional
        Abscissae (default ``n`` points over the input's bounds, or its sets' span, +10 %).
    n : int
        Number of points when ``x`` is not given.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    v = _input_of(system_or_input, which)
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 3.0))
    xs = np.linspace(*_range_of(v, 0.1), int(n)) if x is None else np.asarray(x, float)
    for j, s in enumerate(v.sets):
        lo, hi = s.lower(xs), s.upper(xs)
        color = f"C{j % 10}"
        ax.fill_between(xs, lo, hi, color=color, alpha=0.25, lw=0)
        ax.plot(xs, hi, color=color, lw=1.4, label=s.name or f"set {j}")
        ax.plot(xs, lo, color=color, lw=1.0, ls="--")
    ax.set_xlabel(v.name)
    ax.set_ylabel("membership grade")
    ax.set_ylim(-0.02, 1.05)
    ax.legend(frameon=False, fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_surface(system, theta=None, inputs: Sequence[int | str] | None = None,
                 fixed: dict[str, float] | None = None, method: str | None = None,
                 n: int = 41, ax=None, band: bool = True) -> Any:
    """Output surface y(x) with its type-reduced band [y_l, y_r].

    Over one input: ``y`` as a line and ``[y_l, y_r]`` shaded. Over two inputs: ``y`` as a 3-D
    surface with ``y_l`` and ``y_r`` as wireframes. The other inputs are held at ``fixed`` (by
    name; default the middle of their range).

    Parameters
    ----------
    system : IT2FLS
        The system.
    theta : array_like, optional
        Consequents (default the system's).
    inputs : sequence of int or str, optional
        One or two inputs to vary (default the first one or two).
    fixed : dict, optional
        Values of the other inputs, by name.
    method : str, optional
        Type-reduction method (default the system's).
    n : int
        Grid points per varied input.
    ax : matplotlib Axes, optional
        Axes to draw on (3-D axes for two inputs); default a new figure.
    band : bool
        Draw ``[y_l, y_r]`` as well as ``y``.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    names = list(system.input_names)
    if inputs is None:
        inputs = list(range(min(2, len(names))))
    idx = [names.index(i) if isinstance(i, str) else int(i) for i in inputs]
    if not 1 <= len(idx) <= 2 or len(set(idx)) != len(idx) or not all(0 <= i < len(names)
                                                                       for i in idx):
        raise ValueError(f"inputs must name one or two distinct inputs of {names}, got {inputs!r}")
    fixed = dict(fixed or {})
    unknown = set(fixed) - set(names)
    if unknown:
        raise ValueError(f"fixed names unknown inputs {sorted(unknown)}; inputs: {names}")
    base = np.array([fixed.get(v.name, float(np.mean(_range_of(v)))) for v in system.inputs])
    grids = [np.linspace(*_range_of(system.inputs[i]), int(n)) for i in idx]
    if len(idx) == 1:
        X = np.tile(base, (grids[0].size, 1))
        X[:, idx[0]] = grids[0]
        out = system.evaluate(X, theta=theta, method=method)
        if ax is None:
            _, ax = plt.subplots(figsize=(5.0, 3.2))
        if band:
            ax.fill_between(grids[0], out.y_l, out.y_r, alpha=0.3, lw=0, label="[y_l, y_r]")
        ax.plot(grids[0], out.y, lw=1.5, label="y")
        ax.set_xlabel(names[idx[0]])
        ax.set_ylabel("y")
        ax.legend(frameon=False)
        ax.grid(alpha=0.3)
        return ax
    G1, G2 = np.meshgrid(grids[0], grids[1])
    X = np.tile(base, (G1.size, 1))
    X[:, idx[0]] = G1.ravel()
    X[:, idx[1]] = G2.ravel()
    out = system.evaluate(X, theta=theta, method=method)
    shape = G1.shape
    if ax is None:
        fig = plt.figure(figsize=(5.5, 4.2))
        ax = fig.add_subplot(projection="3d")
    ax.plot_surface(G1, G2, out.y.reshape(shape), cmap="viridis", lw=0, alpha=0.9)
    if band:
        step = max(1, int(n) // 8)
        ax.plot_wireframe(G1, G2, out.y_l.reshape(shape), rstride=step, cstride=step, color="C3",
                          lw=0.5, label="y_l")
        ax.plot_wireframe(G1, G2, out.y_r.reshape(shape), rstride=step, cstride=step, color="C0",
                          lw=0.5, label="y_r")
    ax.set_xlabel(names[idx[0]])
    ax.set_ylabel(names[idx[1]])
    ax.set_zlabel("y")
    return ax
