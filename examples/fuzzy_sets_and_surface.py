"""Interval type-2 fuzzy sets and the output surface of a two-input IT2 fuzzy logic system.

Saves two figures:

* ``it2_sets_fou.png`` — upper and lower membership functions and the footprint of uncertainty
  (FOU) of the two kinds of Gaussian IT2 sets and of a triangular IT2 set (MATLAB's lower scale
  and lag), and a 3-set partition of an input (the controller's velocity range, drawn with
  ``fahv.fuzzy.plot_sets``);
* ``it2_output_surface.png`` — the output y = theta^T phi(x) of equation (17) of a two-input grid
  system, with its type-reduced band [y_l, y_r] along slices.

Usage::

    python examples/fuzzy_sets_and_surface.py [OUTPUT_DIR]      # default: current directory
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fahv.fuzzy import (GaussianUncertainMean, GaussianUncertainStd, grid_system,  # noqa: E402
                        plot_sets, triangular_it2)

plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.labelsize": 9,
                     "legend.fontsize": 8, "figure.dpi": 150, "savefig.bbox": "tight"})


def plot_fou(ax, s, x, color, label=None):
    """Upper MF (solid), lower MF (dashed) and the FOU between them (shaded)."""
    lo, hi = s.lower(x), s.upper(x)
    ax.fill_between(x, lo, hi, color=color, alpha=0.25, lw=0,
                    label="FOU" if label is None else label)
    ax.plot(x, hi, color=color, lw=1.4, label="upper MF" if label is None else None)
    ax.plot(x, lo, color=color, lw=1.0, ls="--", label="lower MF" if label is None else None)


def figure_sets(out: Path) -> Path:
    fig, axes = plt.subplots(1, 4, figsize=(13.5, 2.9))
    x = np.linspace(-3, 3, 601)

    ax = axes[0]
    plot_fou(ax, GaussianUncertainStd(0.0, 0.5, 1.0), x, "C0")
    ax.set_title("(a) uncertain standard deviation\n$c=0$, $\\sigma\\in[0.5, 1]$")

    ax = axes[1]
    plot_fou(ax, GaussianUncertainMean(-0.5, 0.5, 0.6), x, "C3")
    ax.set_title("(b) uncertain mean\n$m\\in[-0.5, 0.5]$, $\\sigma=0.6$")

    ax = axes[2]
    plot_fou(ax, triangular_it2(-2.0, 0.0, 2.0, lower_scale=0.8, lower_lag=(0.2, 0.4)), x, "C2")
    ax.set_title("(c) triangle, lower scale 0.8\nlower lag (0.2, 0.4)")

    for ax in axes[:3]:
        ax.set_xlabel("$x$")
        ax.set_ylabel("membership grade")
        ax.set_ylim(-0.02, 1.05)
        ax.legend(loc="upper right", frameon=False)
        ax.grid(alpha=0.3)

    ax = axes[3]
    fls = grid_system([(7600.0, 9100.0)], n_sets=3, sigma_ratio=0.7, names=["V"])
    plot_sets(fls, "V", ax=ax, x=np.linspace(7200, 9500, 600))
    ax.set_title("(d) 3-set grid on $V$, $\\sigma_{lo}/\\sigma_{hi}=0.7$")
    ax.set_xlabel("$V$ (ft/s)")
    fig.tight_layout()
    path = out / "it2_sets_fou.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def figure_surface(out: Path) -> Path:
    fls = grid_system([(-1.0, 1.0), (-1.0, 1.0)], n_sets=5, sigma_ratio=0.6, width=0.6,
                      names=["x1", "x2"])
    # Consequents sampled from a smooth function, so the surface is easy to read.
    c = np.array([[s.center for s in v.sets] for v in fls.inputs])
    rules = fls.rules.array
    theta = np.sin(1.5 * c[0, rules[:, 0]]) + 0.8 * c[1, rules[:, 1]] + 0.3 * c[1, rules[:, 1]] ** 2
    n = 61
    g = np.linspace(-1.2, 1.2, n)
    X1, X2 = np.meshgrid(g, g)
    out_ = fls.evaluate(np.column_stack([X1.ravel(), X2.ravel()]), theta=theta)
    Y = out_.y.reshape(n, n)
    YL = out_.y_l.reshape(n, n)
    YR = out_.y_r.reshape(n, n)

    fig = plt.figure(figsize=(10.5, 3.6))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot_surface(X1, X2, Y, cmap="viridis", lw=0, antialiased=True, alpha=0.95)
    ax.plot_wireframe(X1, X2, YL, rstride=6, cstride=6, color="C3", lw=0.4, alpha=0.7)
    ax.plot_wireframe(X1, X2, YR, rstride=6, cstride=6, color="C0", lw=0.4, alpha=0.7)
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    ax.set_zlabel("$y$")
    ax.set_title("(a) $y=\\theta^T\\varphi(x)$; $y_l$ red, $y_r$ blue")
    ax.view_init(elev=28, azim=-58)

    ax = fig.add_subplot(1, 3, 2)
    cs = ax.contourf(X1, X2, YR - YL, levels=15, cmap="magma")
    fig.colorbar(cs, ax=ax, shrink=0.85, label="$y_r - y_l$")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    ax.set_title("(b) width of the type-reduced set")
    ax.set_aspect("equal")

    ax = fig.add_subplot(1, 3, 3)
    for k, x2 in enumerate((-0.8, 0.0, 0.8)):
        xs = np.column_stack([g, np.full_like(g, x2)])
        o = fls.evaluate(xs, theta=theta)
        ax.fill_between(g, o.y_l, o.y_r, color=f"C{k}", alpha=0.25, lw=0)
        ax.plot(g, o.y, color=f"C{k}", lw=1.4, label=f"$x_2={x2:+.1f}$")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$y$ and $[y_l, y_r]$")
    ax.set_title("(c) slices: $y$ with its band $[y_l, y_r]$")
    ax.legend(frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "it2_output_surface.png"
    fig.savefig(path)
    plt.close(fig)
    return path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path.cwd()
    out.mkdir(parents=True, exist_ok=True)
    for path in (figure_sets(out), figure_surface(out)):
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
