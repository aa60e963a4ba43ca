"""Independent references for the fuzzy tests: brute-force type reduction and NumPy membership.

Written from the definitions only (no switch points, no sorting), so it shares no logic with the
kernels: y_l and y_r are the minimum and maximum of the linear-fractional function
sum(f theta)/sum(f) over the vertices of the firing box, which is where its extrema lie.
"""

from __future__ import annotations

import itertools

import numpy as np


def apply_fallback(f_lo, f_hi):
    """The documented degenerate-firing convention (SPEC 3): zero lower -> upper; zero upper -> 1."""
    f_lo = np.asarray(f_lo, float).copy()
    f_hi = np.asarray(f_hi, float).copy()
    if f_hi.max() > 0.0:
        # The result is invariant to a common factor; dividing by the largest firing keeps
        # subnormal inputs from losing their precision in the products below.
        f_lo, f_hi = f_lo / f_hi.max(), f_hi / f_hi.max()
    if f_hi.sum() == 0.0:
        return np.ones_like(f_lo), np.ones_like(f_hi)
    if f_lo.sum() == 0.0:
        return f_hi.copy(), f_hi
    return f_lo, f_hi


def brute_force(theta, f_lo, f_hi):
    """(y_l, y_r) by enumerating all 2^M vertices of the firing box (M <= ~14)."""
    theta = np.asarray(theta, float)
    f_lo, f_hi = apply_fallback(f_lo, f_hi)
    M = theta.size
    choices = np.array(list(itertools.product((0, 1), repeat=M)), dtype=bool)   # (2^M, M)
    F = np.where(choices, f_hi[None, :], f_lo[None, :])
    # Each vertex's average is invariant to scaling that vertex: scale its largest firing to 1,
    # so that subnormal firing keeps its precision in F @ theta.
    top = F.max(axis=1, keepdims=True)
    F = F / np.where(top > 0, top, 1.0)
    den = F.sum(axis=1)
    ok = den > 0
    vals = (F[ok] @ theta) / den[ok]
    return vals.min(), vals.max()


def gauss(x, c, s):
    return np.exp(-((np.asarray(x, float) - c) ** 2) / (2.0 * s * s))


def grades_std(x, c, s_lo, s_hi):
    return gauss(x, c, s_lo), gauss(x, c, s_hi)


def grades_mean(x, c1, c2, s):
    x = np.asarray(x, float)
    upper = np.where(x < c1, gauss(x, c1, s), np.where(x > c2, gauss(x, c2, s), 1.0))
    lower = np.minimum(gauss(x, c1, s), gauss(x, c2, s))
    return lower, upper


def firing_reference(x, kinds, mf, rules):
    """Firing interval from the NumPy membership functions above (product t-norm)."""
    M, p = rules.shape
    f_lo = np.ones(M)
    f_hi = np.ones(M)
    for r in range(M):
        for i in range(p):
            j = rules[r, i]
            c1, c2, s_lo, s_hi = mf[i, j, :4]
            if kinds[i, j] == 0:
                lo, hi = grades_std(x[i], c1, s_lo, s_hi)
            else:
                lo, hi = grades_mean(x[i], c1, c2, s_hi)
            f_lo[r] *= lo
            f_hi[r] *= hi
    return f_lo, f_hi


def switch_scan(theta, f_lo, f_hi):
    """(y_l, y_r) by evaluating every switch point of the sorted order with NumPy (any M)."""
    theta = np.asarray(theta, float)
    f_lo, f_hi = apply_fallback(f_lo, f_hi)
    o = np.argsort(theta, kind="stable")
    t, lo, hi = theta[o], f_lo[o], f_hi[o]
    M = t.size
    k = np.arange(M + 1)[:, None]
    i = np.arange(M)[None, :]
    FL = np.where(i < k, hi, lo)        # y_l: upper firing below the switch
    FR = np.where(i < k, lo, hi)        # y_r: lower firing below the switch
    FL = FL / FL.max(axis=1, keepdims=True)
    FR = FR / FR.max(axis=1, keepdims=True)
    return ((FL @ t) / FL.sum(1)).min(), ((FR @ t) / FR.sum(1)).max()


def random_firing(rng, M, *, ties=False, zeros=False):
    """A random (theta, f_lo, f_hi) case; ``ties`` draws theta from few integers (negatives too)."""
    if ties:
        theta = rng.integers(-3, 4, size=M).astype(float) * rng.choice([1.0, 0.5, 7.0])
    else:
        theta = rng.normal(size=M) * rng.uniform(0.1, 50.0) + rng.normal() * 5.0
    f_hi = rng.random(M)
    f_lo = f_hi * rng.random(M)
    if zeros:
        f_lo[rng.random(M) < 0.5] = 0.0
    return theta, f_lo, f_hi


def random_system(rng, p=None, kinds_mix=True):
    """A random packed system (kinds, mf, rules) with a grid or explicit rule list."""
    p = int(rng.integers(1, 4)) if p is None else p
    n = rng.integers(1, 4, size=p)
    nmax = int(n.max())
    kinds = np.full((p, nmax), -1, np.int64)
    mf = np.tile(np.array([0.0, 0.0, 1.0, 1.0]), (p, nmax, 1))
    for i in range(p):
        for j in range(n[i]):
            if kinds_mix and rng.random() < 0.4:
                c1 = rng.normal()
                c2 = c1 + rng.uniform(0.0, 1.0)
                s = rng.uniform(0.2, 1.5)
                kinds[i, j] = 1
                mf[i, j] = [c1, c2, s, s]
            else:
                c = rng.normal()
                s_hi = rng.uniform(0.2, 1.5)
                s_lo = s_hi * rng.uniform(0.2, 1.0)
                kinds[i, j] = 0
                mf[i, j] = [c, c, s_lo, s_hi]
    grid = np.array(list(itertools.product(*(range(v) for v in n))), np.int64).reshape(-1, p)
    if rng.random() < 0.5 and grid.shape[0] > 1:
        keep = rng.random(grid.shape[0]) < 0.7
        keep[rng.integers(grid.shape[0])] = True
        rules = np.ascontiguousarray(grid[keep][rng.permutation(int(keep.sum()))])
    else:
        rules = grid
    return kinds, mf, rules
