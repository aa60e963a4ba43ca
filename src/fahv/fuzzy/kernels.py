"""Compiled kernels of the interval type-2 fuzzy logic system (paper section IV).

Everything here is ``@njit(cache=True)`` so that the controller's compiled code can call it inside
its right-hand side. The single-input kernels :func:`it2_output` and :func:`it2_full` take a
caller-owned scratch array ``work`` (float64, at least :func:`it2_work_size` words) and then
allocate nothing; without it they allocate their scratch on every call. The packed
representation of a system is three arrays:

``kinds`` : int64 (p, nmax)
    Kind of set ``j`` of input ``i``: :data:`KIND_UNCERTAIN_STD`, :data:`KIND_UNCERTAIN_MEAN`,
    :data:`KIND_TRAPEZOID`, or :data:`KIND_NONE` for padding when inputs have different numbers
    of sets.
``mf`` : float64 (p, nmax, N_MF_PARAMS)
    Kind 0: ``[c, c, s_lo, s_hi, ...]``, upper MF ``exp(-(x - c)^2 / (2 s_hi^2))``, lower MF the
    same with ``s_lo <= s_hi``. Kind 1: ``[c1, c2, s, s, ...]``, means in ``[c1, c2]``, upper MF 1
    between them and the one-sided Gaussians outside, lower MF the smaller of the two Gaussians.
    Kind 2: ``[a, b, c, d, a_lo, d_lo, h]``, upper MF the trapezoid with feet ``a, d`` and
    shoulders ``b, c`` (a triangle when ``b == c``), lower MF ``h`` times the trapezoid with feet
    ``a_lo, d_lo`` and the same shoulders. The Gaussian kinds use the first four columns only.
``rules`` : int64 (M, p)
    The set index used by each input in each rule.

Type reduction is centre-of-sets with crisp consequent centroids ``theta`` (M,). The paper writes
the defuzzified output as equation (17),

    y = (y_l + y_r) / 2 = theta^T (xi_l + xi_r) / 2 = theta^T phi(x),

with ``xi_l``, ``xi_r`` the firing vectors normalised at the left and right switch points, and
uses it in the approximators (18). All kernels return ``phi`` (the regressor of the adaptive
laws) and ``y = theta^T phi``.

Switch points are counts in ascending-``theta`` order (Mendel's L and R): ``y_l`` uses the upper
firing for the ``k_l`` rules with the smallest ``theta`` and the lower firing for the rest;
``y_r`` uses the lower firing for the ``k_r`` smallest and the upper firing for the rest. The
approximations (Nie–Tan, Wu–Mendel) have no switch points and report :data:`SWITCH_NONE`.

Conventions shared by every method:

* Firing is computed with a common factor removed: every firing is divided by the largest upper
  firing over the rules (grids: per input, the largest upper grade is scaled to 1; explicit rule
  lists: per-rule sums of log grades). Type reduction is invariant to a common factor, and this
  keeps inputs far outside the sets from underflowing every firing to 0.
* The exact methods also scale ``theta`` by a power of two (exact) when its largest magnitude is
  outside [2^-21, 2^20]: consequents of any magnitude (1e-200 or 1e200) reduce alike.
* If the lower firing is 0 for every rule, it is replaced by the upper firing (the system is then
  the type-1 weighted average with the upper firing); nothing divides by 0. If the upper firing
  is 0 everywhere too, every rule is treated as fully fired. Wu–Mendel also applies the first
  fallback when sum(f_lo) is below 1e-250 sum(f_hi), where its slopes would overflow.
* Lower firing that is positive but tiny (its sum below 2^-500 of the largest upper firing,
  subnormal included) is handled exactly on a slower path: every weighted average is evaluated
  with its own power-of-two scale, so no product loses bits to underflow.
* KM, EKM and EIASC end with the same check: from their switch point they walk to the one that
  satisfies theta_k <= y <= theta_k+1, deciding each step by the sign of two sums of
  non-negative terms (not by comparing a rounded y with theta), so rounding cannot stop them at
  a wrong switch point.
* Ties: only boundaries between distinct ``theta`` values are switch-point candidates; on equal
  values the lowest switch point wins. If all ``theta`` are equal (``theta = 0`` at start-up),
  ``k_l = k_r = 0``, so ``phi = (f_lo / sum f_lo + f_hi / sum f_hi) / 2`` for every exact
  method.
* Inputs must be finite (NaN propagates to the output; nothing raises inside a right-hand side
  except for an unknown method or a too small ``work``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

__all__ = [
    "METHOD_EXACT", "METHOD_KM", "METHOD_EKM", "METHOD_EIASC", "METHOD_NIE_TAN",
    "METHOD_WU_MENDEL", "N_METHODS", "KIND_NONE", "KIND_UNCERTAIN_STD", "KIND_UNCERTAIN_MEAN",
    "KIND_TRAPEZOID", "N_MF_PARAMS", "N_WORK_ROWS", "SWITCH_NONE", "it2_work_size", "it2_work",
    "it2_work_rows", "it2_fire", "it2_fire_extended", "is_grid_extension", "it2_reduce_fired",
    "membership_grades",
    "firing_interval", "firing_interval_scaled", "type_reduce", "wu_mendel_bounds", "it2_output",
    "it2_full", "it2_output_batch", "it2_full_batch", "it2_full_batch_rows",
]

METHOD_EXACT = 0
METHOD_KM = 1
METHOD_EKM = 2
METHOD_EIASC = 3
METHOD_NIE_TAN = 4
METHOD_WU_MENDEL = 5
N_METHODS = 6

KIND_NONE = -1
KIND_UNCERTAIN_STD = 0
KIND_UNCERTAIN_MEAN = 1
KIND_TRAPEZOID = 2

# Columns of mf: the trapezoid needs seven (upper a, b, c, d; lower feet; lower height).
N_MF_PARAMS = 7

SWITCH_NONE = -1

# Insertion sort is stable and allocation-free; beyond this size a stable mergesort wins.
_INSERTION_SORT_MAX = 48

# With the largest upper firing scaled to 1 and 2^-21 <= max|theta| <= 2^20, a total lower firing of at least
# 2^-500 keeps every candidate's denominator >= 2^-500: products and cross-multiplications then
# stay clear of the subnormal range by far more than the 1e-12 the results are exact to.
_FAST_MIN = 2.0 ** -500

# error_model="numpy" gives IEEE division (no zero checks, no exceptions from inside a
# right-hand side). Each call of a compiled function costs a pair of atomic reference-count
# operations per array argument, which would dominate the cost of a call here: the small and
# hot helpers are therefore inlined (``_inline``) into a few stage functions (sort, firing,
# reduction), and only the stages and the rarer paths are real calls. Inlining a stage as well
# would save a call per evaluation but compile it again inside every kernel and controller, for
# every argument type (20-60 s each on a cold cache; benchmarks/bench_compile.py).
_helper = njit(cache=True, error_model="numpy")
_inline = njit(cache=True, error_model="numpy", inline="always")


# --------------------------------------------------------------------------------------------
# Scratch layout
# --------------------------------------------------------------------------------------------

# Rows of the scratch ``work`` viewed as a (N_WORK_ROWS, W) array, W = max(M + 1, p nmax):
# grades (lower, upper), firing in rule order (lower, upper), sorted theta and firing, the four
# suffix sums of the exact method, and four int64 rows (read through an int64 view of the same
# memory): the sort order, merge-sort scratch, the grid odometer and its limits. Indexing a row
# of a 2-D array needs neither views (whose reference counting would cost more than the work
# here) nor negative-index checks inside the loops.
_R_GL, _R_GU, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA = 0, 1, 2, 3, 4, 5, 6, 7
_R_ORDER, _R_MERGE, _R_ODO = 11, 12, 13
N_WORK_ROWS = 15


@njit(cache=True)
def _work_width(p, nmax, M):
    return max(M + 1, p * nmax)


@njit(cache=True)
def it2_work_size(kinds, rules):
    """Number of float64 words of scratch :func:`it2_output` and :func:`it2_full` need.

    ``15 * max(M + 1, p nmax)`` for ``kinds`` of shape (p, nmax) and ``rules`` of shape (M, p).

    Parameters
    ----------
    kinds : int64 (p, nmax)
        Set kinds of the packed system.
    rules : int64 (M, p)
        Rules of the packed system.

    Returns
    -------
    int
    """
    return N_WORK_ROWS * _work_width(kinds.shape[0], kinds.shape[1], rules.shape[0])


@njit(cache=True)
def it2_work(kinds, rules):
    """Scratch for the single-input kernels, shaped ``(N_WORK_ROWS, max(M + 1, p nmax))``.

    The kernels accept either this 2-D array or a flat one of :func:`it2_work_size` words; the
    2-D form is used as it is (a flat one is reshaped on every call, which costs about as much as
    a tenth of a small system's evaluation).

    Parameters
    ----------
    kinds : int64 (p, nmax)
        Set kinds of the packed system.
    rules : int64 (M, p)
        Rules of the packed system.

    Returns
    -------
    work : float64 (N_WORK_ROWS, W)
    """
    return np.empty((N_WORK_ROWS, _work_width(kinds.shape[0], kinds.shape[1], rules.shape[0])))


@njit(cache=True, inline="always")
def it2_work_rows(kinds, rules, work):
    """The scratch ``work`` as the 2-D rows the kernels use: a flat scratch reshaped once.

    A caller that evaluates several systems per step on one flat scratch calls this once and
    passes the result to each kernel (a flat scratch would be reshaped on every call). A 2-D
    scratch is returned as it is; either is checked for size.

    Parameters
    ----------
    kinds, rules : arrays
        The packed system with the widest scratch among those the rows will serve.
    work : float64 array
        Flat (at least :func:`it2_work_size` words) or 2-D (:func:`it2_work`).

    Returns
    -------
    rows : float64 (N_WORK_ROWS, W), a view of ``work``
    """
    return _rows(work, _work_width(kinds.shape[0], kinds.shape[1], rules.shape[0]))


def _rows(work, W):
    """The scratch as its ``(N_WORK_ROWS, W)`` rows (compiled code only)."""
    raise NotImplementedError("_rows is only available inside compiled code")


@overload(_rows, inline="always")
def _rows_impl(work, W):
    """A 2-D scratch is used as it is; a flat one is reshaped (both are checked for size)."""
    if work.ndim == 2:
        def rows_2d(work, W):
            if work.shape[0] < N_WORK_ROWS or work.shape[1] < W:
                raise ValueError("work is too small: it needs the shape of it2_work(kinds, rules)"
                                 " = (15, max(M + 1, p nmax))")
            return work
        return rows_2d

    def rows_flat(work, W):
        if work.shape[0] < N_WORK_ROWS * W:
            raise ValueError("work is too small: it needs it2_work_size(kinds, rules) = "
                             "15 max(M + 1, p nmax) float64 words")
        return work[:N_WORK_ROWS * W].reshape(N_WORK_ROWS, W)
    return rows_flat


def _scratch(work, kinds, rules):
    """The caller's scratch, or a new one when there is none (compiled code only)."""
    raise NotImplementedError("_scratch is only available inside compiled code")


@overload(_scratch, inline="always")
def _scratch_impl(work, kinds, rules):
    """Chosen by type, so that a public kernel inlines its body once: a branch on ``work is
    None`` is not removed for an array ``work``, and both of its arms would be compiled."""
    if work is None or isinstance(work, (types.NoneType, types.Omitted)):
        return lambda work, kinds, rules: np.empty(it2_work_size(kinds, rules))
    return lambda work, kinds, rules: work


# --------------------------------------------------------------------------------------------
# Membership and firing
# --------------------------------------------------------------------------------------------

@_inline
def _log_gauss(kind, c1, c2, s_lo, s_hi, xi):
    """(log lower grade, log upper grade) of a Gaussian set at ``xi``."""
    if kind == KIND_UNCERTAIN_STD:
        d = xi - c1
        a = d / s_lo
        b = d / s_hi
        return -0.5 * a * a, -0.5 * b * b
    # Uncertain mean: the upper MF is flat between the means, the lower MF follows the farther mean.
    if xi < c1:
        du = xi - c1
    elif xi > c2:
        du = xi - c2
    else:
        du = 0.0
    if xi <= 0.5 * (c1 + c2):
        dl = xi - c2
    else:
        dl = xi - c1
    a = dl / s_lo
    b = du / s_hi
    return -0.5 * a * a, -0.5 * b * b


@_inline
def _trap(a, b, c, d, x):
    """Trapezoid with feet a <= d and shoulders b <= c (vertical sides where a == b or c == d)."""
    if x < b:
        if x <= a:
            return 0.0
        return (x - a) / (b - a)
    if x > c:
        if x >= d:
            return 0.0
        return (d - x) / (d - c)
    return 1.0


@_inline
def _log(g):
    return math.log(g) if g > 0.0 else -np.inf


@_inline
def _set_log_grades(kinds, mf, i, j, xi):
    """(log lower, log upper) grade of set j of input i at ``xi``; -inf for a zero grade."""
    k = kinds[i, j]
    if k == KIND_TRAPEZOID:
        up = _trap(mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3], xi)
        lo = mf[i, j, 6] * _trap(mf[i, j, 4], mf[i, j, 1], mf[i, j, 2], mf[i, j, 5], xi)
        return _log(lo), _log(up)
    return _log_gauss(k, mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3], xi)


@njit(cache=True, error_model="numpy")
def membership_grades(x, kinds, mf, g_lo, g_hi):
    """Lower and upper membership grades of every set, unscaled.

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds, mf : arrays
        Packed sets (see the module docstring).
    g_lo, g_hi : float64 (p, nmax)
        Written; padding entries are set to 0.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    for i in range(p):
        for j in range(nmax):
            if kinds[i, j] < 0:
                g_lo[i, j] = 0.0
                g_hi[i, j] = 0.0
            else:
                a, b = _set_log_grades(kinds, mf, i, j, x[i])
                g_lo[i, j] = math.exp(a)
                g_hi[i, j] = math.exp(b)


@_inline
def _scaled_grades(xv, xo, kinds, mf, w):
    """Grades with the largest upper grade of each input scaled to 1, into rows GL and GU of ``w``.

    Lower grade of set j of input i at ``w[_R_GL, i*nmax + j]``, upper in row ``_R_GU``; the input
    is ``xv[xo:xo + p]``. Returns the total log scale removed (-inf when some input has no set
    with a positive upper grade; its grades are then all 0).
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    off = p * nmax
    log_scale = 0.0
    for i in range(p):
        m = -np.inf
        base = i * nmax
        xi = xv[xo + i]
        for j in range(nmax):
            k = kinds[i, j]
            if k >= 0:
                if k == KIND_TRAPEZOID:
                    a, b = _set_log_grades(kinds, mf, i, j, xi)
                else:
                    a, b = _log_gauss(k, mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3], xi)
                w[_R_GL, base + j] = a
                w[_R_GU, base + j] = b
                if b > m:
                    m = b
        if m == -np.inf:
            # No set of this input covers x (trapezoids): nothing fires.
            for j in range(nmax):
                w[_R_GL, base + j] = 0.0
                w[_R_GU, base + j] = 0.0
        else:
            for j in range(nmax):
                if kinds[i, j] >= 0:
                    w[_R_GL, base + j] = math.exp(w[_R_GL, base + j] - m)
                    w[_R_GU, base + j] = math.exp(w[_R_GU, base + j] - m)
        log_scale += m
    return log_scale


@_helper
def _log_firing(xv, xo, kinds, mf, rules, w, fl, fh):
    """Firing of an explicit rule list from per-rule sums of log grades; returns the log scale.

    Every firing is divided by the largest upper firing over the rules, so that the lower firing
    keeps every bit it has relative to it (scaling by the largest grade of each input, over sets
    no rule may use, could underflow it).
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    off = p * nmax
    M = rules.shape[0]
    for i in range(p):
        for j in range(nmax):
            if kinds[i, j] >= 0:
                a, b = _set_log_grades(kinds, mf, i, j, xv[xo + i])
                w[_R_GL, i * nmax + j] = a
                w[_R_GU, i * nmax + j] = b
    lmax = -np.inf
    for r in range(M):
        sl = 0.0
        su = 0.0
        for i in range(p):
            idx = i * nmax + rules[r, i]
            sl += w[_R_GL, idx]
            su += w[_R_GU, idx]
        w[fl, r] = sl
        w[fh, r] = su
        if su > lmax:
            lmax = su
    if lmax == -np.inf:
        for r in range(M):
            w[fl, r] = 0.0
            w[fh, r] = 0.0
        return lmax
    for r in range(M):
        w[fl, r] = math.exp(w[fl, r] - lmax)
        w[fh, r] = math.exp(w[fh, r] - lmax)
    return lmax


@_inline
def _grid_products(kinds, rules, w, fl, fh, iw, io):
    """Products of a full grid in C order (last input fastest), one multiply per rule.

    Every row of ``rules`` is verified on the way and False is returned at the first row that is
    not the grid's (the caller then takes the general path), so any rule list stays correct.
    p <= 3 runs on registers; larger p uses an odometer in int rows ``io`` and ``io + 1``.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    off = p * nmax
    M = rules.shape[0]
    total = 1
    for i in range(p):
        n = 0
        for j in range(nmax):
            if kinds[i, j] >= 0:
                n += 1
        iw[io + 1, i] = n
        iw[io, i] = 0
        total *= n
    if total != M:
        return False
    if p == 1:
        for r in range(M):
            if rules[r, 0] != r:
                return False
            w[fl, r] = w[_R_GL, r]
            w[fh, r] = w[_R_GU, r]
        return True
    if p == 2:
        n0 = iw[io + 1, 0]
        n1 = iw[io + 1, 1]
        r = 0
        for a in range(n0):
            la = w[_R_GL, a]
            ua = w[_R_GU, a]
            for b in range(n1):
                if rules[r, 0] != a or rules[r, 1] != b:
                    return False
                w[fl, r] = la * w[_R_GL, nmax + b]
                w[fh, r] = ua * w[_R_GU, nmax + b]
                r += 1
        return True
    if p == 3:
        n0 = iw[io + 1, 0]
        n1 = iw[io + 1, 1]
        n2 = iw[io + 1, 2]
        r = 0
        for a in range(n0):
            la = w[_R_GL, a]
            ua = w[_R_GU, a]
            for b in range(n1):
                lab = la * w[_R_GL, nmax + b]
                uab = ua * w[_R_GU, nmax + b]
                for c in range(n2):
                    if rules[r, 0] != a or rules[r, 1] != b or rules[r, 2] != c:
                        return False
                    w[fl, r] = lab * w[_R_GL, 2 * nmax + c]
                    w[fh, r] = uab * w[_R_GU, 2 * nmax + c]
                    r += 1
        return True
    # p > 3: odometer over the first p - 1 inputs, registers for the last one.
    last = p - 1
    nl = iw[io + 1, last]
    lbase = last * nmax
    r = 0
    while True:
        pl = 1.0
        pu = 1.0
        for i in range(last):
            idx = i * nmax + iw[io, i]
            pl *= w[_R_GL, idx]
            pu *= w[_R_GU, idx]
        for c in range(nl):
            for i in range(last):
                if rules[r, i] != iw[io, i]:
                    return False
            if rules[r, last] != c:
                return False
            w[fl, r] = pl * w[_R_GL, lbase + c]
            w[fh, r] = pu * w[_R_GU, lbase + c]
            r += 1
        i = last - 1
        while i >= 0:
            iw[io, i] += 1
            if iw[io, i] < iw[io + 1, i]:
                break
            iw[io, i] = 0
            i -= 1
        if i < 0:
            return True


@_helper
def _firing_scaled_into(xv, xo, kinds, mf, rules, w, fl, fh, iw, io):
    """Firing interval divided by the largest upper firing, in rule order, in rows fl, fh.

    Uses rows GL and GU of ``w`` for the grades. Returns the log scale removed: true firing =
    scaled * exp(log_scale).
    """
    log_scale = _scaled_grades(xv, xo, kinds, mf, w)
    # A grid holds the rule built from every input's largest upper grade: the per-input scaling
    # is then exactly the division by the largest upper firing.
    if _grid_products(kinds, rules, w, fl, fh, iw, io):
        return log_scale
    return _log_firing(xv, xo, kinds, mf, rules, w, fl, fh)


@njit(cache=True, error_model="numpy")
def firing_interval(x, kinds, mf, rules, f_lo, f_hi):
    """Firing interval ``[f_lo, f_hi]`` of every rule: products of lower and upper grades.

    The textbook values (paper section IV), which may underflow to 0 far from the sets.

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds, mf, rules : arrays
        Packed system (see the module docstring).
    f_lo, f_hi : float64 (M,)
        Written.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    g_lo = np.empty((p, nmax))
    g_hi = np.empty((p, nmax))
    membership_grades(x, kinds, mf, g_lo, g_hi)
    M = rules.shape[0]
    for r in range(M):
        f1 = 1.0
        f2 = 1.0
        for i in range(p):
            j = rules[r, i]
            f1 *= g_lo[i, j]
            f2 *= g_hi[i, j]
        f_lo[r] = f1
        f_hi[r] = f2


@njit(cache=True, error_model="numpy")
def firing_interval_scaled(x, kinds, mf, rules, f_lo, f_hi):
    """Firing interval divided by the largest upper firing, so that it cannot all underflow.

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds, mf, rules : arrays
        Packed system (see the module docstring).
    f_lo, f_hi : float64 (M,)
        Written; the largest ``f_hi`` is 1 (all 0 when no rule fires at all).

    Returns
    -------
    log_scale : float
        ``true firing = f * exp(log_scale)``. Type reduction is invariant to the common factor;
        this is the firing that :func:`it2_output` reduces.
    """
    M = rules.shape[0]
    w = np.empty((N_WORK_ROWS, _work_width(kinds.shape[0], kinds.shape[1], M)))
    iw = w.view(np.int64)
    s = _firing_scaled_into(x, 0, kinds, mf, rules, w, _R_FL, _R_FH, iw, _R_ODO)
    for r in range(M):
        f_lo[r] = w[_R_FL, r]
        f_hi[r] = w[_R_FH, r]
    return s


# --------------------------------------------------------------------------------------------
# Sorting and preparation
# --------------------------------------------------------------------------------------------

@_inline
def _sort_theta(theta, w, ts, iw, order, ws, io):
    """Stable ascending sort into row ``ts`` of ``w`` (values) and row ``order`` of ``iw`` (permutation).

    Insertion sort on the values themselves (no indirect loads) for small M, the controller's case;
    a bottom-up merge sort otherwise, with scratch rows ``ws`` of ``w`` and ``io`` of ``iw``.
    """
    M = theta.shape[0]
    if M <= _INSERTION_SORT_MAX:
        for i in range(M):
            v = theta[i]
            j = i
            while j > 0:
                u = w[ts, j - 1]
                if not u > v:
                    break
                w[ts, j] = u
                iw[order, j] = iw[order, j - 1]
                j -= 1
            w[ts, j] = v
            iw[order, j] = i
        return
    # Insertion-sort runs of _INSERTION_SORT_MAX, then merge runs pairwise (stable: ties take the
    # left run first).
    run = _INSERTION_SORT_MAX
    for s in range(0, M, run):
        e = min(s + run, M)
        for i in range(s, e):
            v = theta[i]
            j = i - 1
            while j >= s and w[ts, j] > v:
                w[ts, j + 1] = w[ts, j]
                iw[order, j + 1] = iw[order, j]
                j -= 1
            w[ts, j + 1] = v
            iw[order, j + 1] = i
    src_v = ts
    src_i = order
    dst_v = ws
    dst_i = io
    src_in_w = True
    width = run
    while width < M:
        for lo in range(0, M, 2 * width):
            mid = min(lo + width, M)
            hi = min(lo + 2 * width, M)
            a = lo
            b = mid
            for k in range(lo, hi):
                if a < mid and (b >= hi or w[src_v, a] <= w[src_v, b]):
                    w[dst_v, k] = w[src_v, a]
                    iw[dst_i, k] = iw[src_i, a]
                    a += 1
                else:
                    w[dst_v, k] = w[src_v, b]
                    iw[dst_i, k] = iw[src_i, b]
                    b += 1
        src_v, dst_v = dst_v, src_v
        src_i, dst_i = dst_i, src_i
        src_in_w = not src_in_w
        width *= 2
    if not src_in_w:
        for k in range(M):
            w[ts, k] = w[ws, k]
            iw[order, k] = iw[io, k]


@_inline
def _needs_sort(method):
    return method == METHOD_EXACT or method == METHOD_KM or method == METHOD_EKM \
        or method == METHOD_EIASC


@_helper
def _order_for(theta, method, w, ts, iw, order, ws, io):
    """Sorted ``theta`` for the exact methods; the identity for the approximations.

    The exact methods get ``theta`` scaled by 2^-e (exact) so that its largest magnitude is in
    [0.5, 1) when it is outside [2^-21, 2^20]; e is returned (0 for the approximations and when
    no scaling is needed) and the outputs are scaled back by 2^e.
    Rows ``ws`` of ``w`` and ``io`` of ``iw`` are scratch for the merge sort of large M.
    """
    M = theta.shape[0]
    if not _needs_sort(method):
        for k in range(M):
            iw[order, k] = k
            w[ts, k] = theta[k]
        return 0
    _sort_theta(theta, w, ts, iw, order, ws, io)
    big = max(abs(w[ts, 0]), abs(w[ts, M - 1]))
    if not (big > 0.0 and big < np.inf):
        return 0
    e = math.frexp(big)[1]
    if -20 <= e <= 20:
        # Close enough to 1 for every bound above (2^-500 denominators): leave theta as it is.
        return 0
    if e != 0:
        if abs(e) <= 1000:
            s = math.ldexp(1.0, -e)
            for k in range(M):
                w[ts, k] *= s
        else:
            # 2^-e itself is out of range: scale each value.
            for k in range(M):
                w[ts, k] = math.ldexp(w[ts, k], -e)
    return e


@_inline
def _gather(M, w, fl, fh, ls, us, iw, order):
    for k in range(M):
        r = iw[order, k]
        w[ls, k] = w[fl, r]
        w[us, k] = w[fh, r]


@_inline
def _fix_degenerate(M, w, ls, us):
    """Apply the underflow fallbacks in place; True when lower firing now equals upper firing.

    NaN firing is left alone so that it propagates to the output.
    """
    slo = 0.0
    shi = 0.0
    for k in range(M):
        slo += w[ls, k]
        shi += w[us, k]
    if shi == 0.0:
        # No rule fires at all: treat every rule as fully fired (a uniform phi).
        for k in range(M):
            w[ls, k] = 1.0
            w[us, k] = 1.0
        return True
    if slo == 0.0:
        # Lower firing underflowed everywhere: fall back to the upper firing.
        for k in range(M):
            w[ls, k] = w[us, k]
        return True
    return False


@_inline
def _sum_lower(M, w, ls):
    s = 0.0
    for k in range(M):
        s += w[ls, k]
    return s


# --------------------------------------------------------------------------------------------
# Switch points on sorted data: row ts ascending, rows ls <= us in the same order
# --------------------------------------------------------------------------------------------

@_inline
def _switch_exact(M, w, ts, ls, us, sfx, fl, fh, iw, order, gather):
    """All M+1 candidate switch points by prefix and suffix sums; the exact minimiser/maximiser.

    Only boundaries between distinct ``theta`` values are candidates: inside a tie group the
    weighted average is monotone in the group's total weight, so its extremum is at an end.
    Candidates are compared as fractions by cross-multiplication (denominators are > 0) when the
    total lower firing is at least 2^-500, and by division otherwise (the caller then checks the
    switch point with rescaled sums); the first best one is kept. With ``gather`` the firing is
    first gathered from rule order (rows fl, fh) into sorted order.
    Returns (k_l, k_r, n_l, d_l, n_r, d_r).
    """
    sa = sfx
    sb = sfx + 1
    sc = sfx + 2
    sd = sfx + 3
    a = 0.0
    b = 0.0
    c = 0.0
    d = 0.0
    w[sa, M] = 0.0
    w[sb, M] = 0.0
    w[sc, M] = 0.0
    w[sd, M] = 0.0
    if gather:
        for k in range(M - 1, -1, -1):
            r = iw[order, k]
            lo = w[fl, r]
            hi = w[fh, r]
            w[ls, k] = lo
            w[us, k] = hi
            t = w[ts, k]
            a += lo * t
            b += lo
            c += hi * t
            d += hi
            w[sa, k] = a
            w[sb, k] = b
            w[sc, k] = c
            w[sd, k] = d
    else:
        for k in range(M - 1, -1, -1):
            lo = w[ls, k]
            hi = w[us, k]
            t = w[ts, k]
            a += lo * t
            b += lo
            c += hi * t
            d += hi
            w[sa, k] = a
            w[sb, k] = b
            w[sc, k] = c
            w[sd, k] = d
    # Every denominator is >= sum(f_lo) = b (f_lo <= f_hi).
    cross = b >= _FAST_MIN
    # k = 0: y_l with all lower firing, y_r with all upper firing.
    nl_best = a
    dl_best = b
    nr_best = c
    dr_best = d
    kl = 0
    kr = 0
    pu_t = 0.0
    pu = 0.0
    pl_t = 0.0
    pl = 0.0
    for k in range(1, M + 1):
        t = w[ts, k - 1]
        hi = w[us, k - 1]
        lo = w[ls, k - 1]
        pu_t += hi * t
        pu += hi
        pl_t += lo * t
        pl += lo
        if k == M or t < w[ts, k]:
            nl = pu_t + w[sa, k]
            dl = pu + w[sb, k]
            nr = pl_t + w[sc, k]
            dr = pl + w[sd, k]
            if cross:
                better_l = nl * dl_best < nl_best * dl
                better_r = nr * dr_best > nr_best * dr
            else:
                better_l = nl / dl < nl_best / dl_best
                better_r = nr / dr > nr_best / dr_best
            if better_l:
                nl_best = nl
                dl_best = dl
                kl = k
            if better_r:
                nr_best = nr
                dr_best = dr
                kr = k
    return kl, kr, nl_best, dl_best, nr_best, dr_best


@_inline
def _value(M, w, ts, lo_below, hi_below, k, left):
    """Weighted average at switch point k: y_l (``left``) or y_r; plain sums."""
    n = 0.0
    d = 0.0
    below = hi_below if left else lo_below
    above = lo_below if left else hi_below
    for i in range(k):
        f = w[below, i]
        n += f * w[ts, i]
        d += f
    for i in range(k, M):
        f = w[above, i]
        n += f * w[ts, i]
        d += f
    return n / d


@_inline
def _count_le(M, w, ts, y):
    """Number of sorted theta <= y (the KM switch point for the current estimate)."""
    lo = 0
    hi = M
    while lo < hi:
        mid = (lo + hi) >> 1
        if w[ts, mid] <= y:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_inline
def _clamp_hull(M, w, ts, y):
    """A weighted average lies in [theta_min, theta_max]; undo rounding that leaves it."""
    return min(max(y, w[ts, 0]), w[ts, M - 1])


@_helper
def _side_sums(M, w, ts, below, above, k, tau, rescale):
    """P = sum_{i<k} f_i (tau - theta_i) and N = sum_{i>=k} f_i (theta_i - tau).

    ``f`` is row ``below`` of ``w`` below the switch point and row ``above`` from it on. The caller picks
    ``tau`` between the two sides, so every term is >= 0 and both sums are exact to a few ulps;
    sign(P - N) = sign(tau - y(k)) then holds whenever it is not a near-tie. With ``rescale``
    (tiny firing) both sums are returned in units of the largest term: every term is formed from
    the mantissas and exponents of its factors, so a term of subnormal weight times a difference
    below 1 is not lost to underflow (it can be all that decides the sign).
    """
    if rescale:
        top = -100000
        for i in range(M):
            f = w[below, i] if i < k else w[above, i]
            d = tau - w[ts, i] if i < k else w[ts, i] - tau
            if f > 0.0 and d > 0.0:
                top = max(top, math.frexp(f)[1] + math.frexp(d)[1])
        P = 0.0
        N = 0.0
        if top == -100000:
            return P, N
        for i in range(M):
            f = w[below, i] if i < k else w[above, i]
            d = tau - w[ts, i] if i < k else w[ts, i] - tau
            if f > 0.0 and d > 0.0:
                mf_, ef = math.frexp(f)
                md, ed = math.frexp(d)
                term = math.ldexp(mf_ * md, ef + ed - top)
                if i < k:
                    P += term
                else:
                    N += term
        return P, N
    P = 0.0
    N = 0.0
    for i in range(k):
        P += w[below, i] * (tau - w[ts, i])
    for i in range(k, M):
        N += w[above, i] * (w[ts, i] - tau)
    return P, N


@_helper
def _settle(M, w, ts, ls, us, k, left, rescale):
    """The switch point where theta_k <= y(k) <= theta_k+1, reached from ``k`` by single steps.

    y_l(k) (``left``) and y_r(k) are unimodal in k, and at a boundary between tie groups both
    move towards the better value exactly when the neighbouring group's theta lies on the other
    side of y(k). That is decided by sign(P - N) of :func:`_side_sums` — sums of non-negative
    terms — instead of comparing a rounded y(k) with theta, which goes wrong by one ulp when y(k)
    sits on a consequent (one rule's firing swamping the others'). Moves down also on equality
    (P = N > 0), so that the lowest of equal switch points is kept; P = N = 0 (terms that may
    have underflowed) decides nothing.
    """
    below = us if left else ls
    above = ls if left else us
    # Start at a boundary between distinct theta (the start of k's tie group).
    while k > 0 and k < M and w[ts, k - 1] == w[ts, k]:
        k -= 1
    moved = False
    while k > 0:
        tau = w[ts, k - 1]
        P, N = _side_sums(M, w, ts, below, above, k, tau, rescale)
        if not P >= N or (P == 0.0 and N == 0.0):
            # (P = N = 0 carries no information: terms may have underflowed; stay.)
            break
        k -= 1
        while k > 0 and w[ts, k - 1] == tau:
            k -= 1
        moved = True
    if moved:
        return k
    while k < M:
        tau = w[ts, k]
        P, N = _side_sums(M, w, ts, below, above, k, tau, rescale)
        if not N > P:
            break
        k += 1
        while k < M and w[ts, k] == tau:
            k += 1
    return k


@_helper
def _switch_km(M, w, ts, ls, us):
    """Karnik–Mendel: from the mean firing, iterate k <- #(theta <= y(k)) until k repeats."""
    n = 0.0
    d = 0.0
    for i in range(M):
        f = 0.5 * (w[ls, i] + w[us, i])
        n += f * w[ts, i]
        d += f
    k0 = _count_le(M, w, ts, _clamp_hull(M, w, ts, n / d))
    kl = k0
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, _value(M, w, ts, ls, us, kl, True)))
        if k2 == kl:
            break
        kl = k2
    kr = k0
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, _value(M, w, ts, ls, us, kr, False)))
        if k2 == kr:
            break
        kr = k2
    return kl, kr


@_helper
def _switch_ekm(M, w, ts, ls, us):
    """Enhanced KM (Wu and Mendel 2009): tuned start, incremental sums."""
    scale = 0.0
    for i in range(M):
        scale += w[us, i]
    tiny = 1e-10 * scale
    # Left: rules below k use the upper firing.
    k = int(M / 2.4 + 0.5)
    a = 0.0
    b = 0.0
    for i in range(M):
        f = w[us, i] if i < k else w[ls, i]
        a += f * w[ts, i]
        b += f
    y = a / b
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, y))
        if k2 == k:
            break
        if k2 > k:
            for i in range(k, k2):
                dd = w[us, i] - w[ls, i]
                a += w[ts, i] * dd
                b += dd
        else:
            for i in range(k2, k):
                dd = w[us, i] - w[ls, i]
                a -= w[ts, i] * dd
                b -= dd
        k = k2
        if not b > tiny:
            # Cancellation in the running sum (tiny lower firing): recompute it.
            a = 0.0
            b = 0.0
            for i in range(M):
                f = w[us, i] if i < k else w[ls, i]
                a += f * w[ts, i]
                b += f
        y = a / b
    kl = k
    # Right: rules below k use the lower firing.
    k = int(M / 1.7 + 0.5)
    a = 0.0
    b = 0.0
    for i in range(M):
        f = w[ls, i] if i < k else w[us, i]
        a += f * w[ts, i]
        b += f
    y = a / b
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, y))
        if k2 == k:
            break
        if k2 > k:
            for i in range(k, k2):
                dd = w[us, i] - w[ls, i]
                a -= w[ts, i] * dd
                b -= dd
        else:
            for i in range(k2, k):
                dd = w[us, i] - w[ls, i]
                a += w[ts, i] * dd
                b += dd
        k = k2
        if not b > tiny:
            a = 0.0
            b = 0.0
            for i in range(M):
                f = w[ls, i] if i < k else w[us, i]
                a += f * w[ts, i]
                b += f
        y = a / b
    return kl, k


@_helper
def _switch_eiasc(M, w, ts, ls, us):
    """Enhanced iterative algorithm with stop condition (Wu and Nie 2011)."""
    a0 = 0.0
    b0 = 0.0
    for i in range(M):
        a0 += w[ls, i] * w[ts, i]
        b0 += w[ls, i]
    # Left: move rules to the upper firing from the smallest theta up.
    a = a0
    b = b0
    k = 0
    while True:
        dk = w[us, k] - w[ls, k]
        a += w[ts, k] * dk
        b += dk
        k += 1
        if k >= M or a / b <= w[ts, k]:
            break
    kl = k
    # Right: move rules to the upper firing from the largest theta down.
    a = a0
    b = b0
    k = M
    while True:
        k -= 1
        dk = w[us, k] - w[ls, k]
        a += w[ts, k] * dk
        b += dk
        if k <= 0 or a / b >= w[ts, k - 1]:
            break
    return kl, k


# --------------------------------------------------------------------------------------------
# Outputs and regressor
# --------------------------------------------------------------------------------------------

@_inline
def _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po):
    """Write phi = (xi_l + xi_r)/2 (17) given the denominators D_l, D_r; returns theta^T phi.

    phi_k = cu us_k + cl ls_k with (cu, cl) constant on three segments of the sorted order.
    """
    il = 0.5 / dl
    ir = 0.5 / dr
    # The batch kernels pass one flat phi for all rows; a row view here would be reference
    # counted on every call.
    k1 = min(kl, kr)
    k2 = max(kl, kr)
    y = 0.0
    for k in range(k1):
        ph = il * w[us, k] + ir * w[ls, k]
        phi[po + iw[order, k]] = ph
        y += ph * w[ts, k]
    c = il + ir
    if kl < kr:
        for k in range(k1, k2):
            ph = c * w[ls, k]
            phi[po + iw[order, k]] = ph
            y += ph * w[ts, k]
    else:
        for k in range(k1, k2):
            ph = c * w[us, k]
            phi[po + iw[order, k]] = ph
            y += ph * w[ts, k]
    for k in range(k2, M):
        ph = il * w[ls, k] + ir * w[us, k]
        phi[po + iw[order, k]] = ph
        y += ph * w[ts, k]
    return y


@_inline
def _finish_switch(M, w, ts, ls, us, iw, order, kl, kr, phi, po):
    """phi and y at given switch points (17); returns (y, y_l, y_r)."""
    nl = 0.0
    dl = 0.0
    for k in range(kl):
        nl += w[us, k] * w[ts, k]
        dl += w[us, k]
    for k in range(kl, M):
        nl += w[ls, k] * w[ts, k]
        dl += w[ls, k]
    nr = 0.0
    dr = 0.0
    for k in range(kr):
        nr += w[ls, k] * w[ts, k]
        dr += w[ls, k]
    for k in range(kr, M):
        nr += w[us, k] * w[ts, k]
        dr += w[us, k]
    y = _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po)
    return y, nl / dl, nr / dr


@_helper
def _scale_exponent(M, w, below, above, k):
    """Exponent that brings the largest weight of switch point k to [1, 2) (0 if all are 0)."""
    m = 0.0
    for i in range(k):
        m = max(m, w[below, i])
    for i in range(k, M):
        m = max(m, w[above, i])
    return 1 - math.frexp(m)[1] if m > 0.0 else 0


@_helper
def _finish_rescaled(M, w, ts, ls, us, iw, order, kl, kr, phi, po):
    """:func:`_finish_switch` with each side's weights scaled by a power of two (tiny firing)."""
    el = _scale_exponent(M, w, us, ls, kl)
    er = _scale_exponent(M, w, ls, us, kr)
    nl = 0.0
    dl = 0.0
    nr = 0.0
    dr = 0.0
    for k in range(M):
        f = math.ldexp(w[us, k] if k < kl else w[ls, k], el)
        g = math.ldexp(w[ls, k] if k < kr else w[us, k], er)
        nl += f * w[ts, k]
        dl += f
        nr += g * w[ts, k]
        dr += g
    y = 0.0
    for k in range(M):
        f = math.ldexp(w[us, k] if k < kl else w[ls, k], el)
        g = math.ldexp(w[ls, k] if k < kr else w[us, k], er)
        ph = 0.5 * (f / dl) + 0.5 * (g / dr)
        phi[po + iw[order, k]] = ph
        y += ph * w[ts, k]
    return y, nl / dl, nr / dr


@_inline
def _finish_nie_tan(M, w, ts, ls, us, iw, order, phi, po):
    """Nie–Tan: the type-1 weighted average with the mean firing (l + u)/2."""
    s = 0.0
    for k in range(M):
        s += w[ls, k] + w[us, k]
    inv = 1.0 / s
    y = 0.0
    for k in range(M):
        ph = (w[ls, k] + w[us, k]) * inv
        phi[po + iw[order, k]] = ph
        y += ph * w[ts, k]
    return y


@_helper
def _wu_mendel_parts(M, w, ts, ls, us):
    """Shared terms of the Wu–Mendel (2002) uncertainty bounds (crisp consequents).

    With a_lo = sum(l theta)/sum(l), a_hi = sum(u theta)/sum(u), theta_1 = min, theta_M = max and
    Delta = sum(u - l), the bounds are

        y_l in [min(a_lo, a_hi) - G, min(a_lo, a_hi)],  y_r in [max(a_lo, a_hi), max(...) + H],
        G = Delta A B / (S_l A + S_u B),  A = sum(l (theta - theta_1))/S_l,
                                          B = sum(u (theta_M - theta))/S_u,
        H = Delta C D / (S_u C + S_l D),  C = sum(u (theta - theta_1))/S_u,
                                          D = sum(l (theta_M - theta))/S_l,

    the published form divided through by S_l S_u so that tiny lower firing cannot overflow it;
    A..D are sums of non-negative terms (no cancellation). Returns
    (i1, iM, sl, su, a_lo, a_hi, G, H, dG/dA, dG/dB, dH/dC, dH/dD).
    """
    i1 = 0
    iM = 0
    for k in range(1, M):
        if w[ts, k] < w[ts, i1]:
            i1 = k
        if w[ts, k] > w[ts, iM]:
            iM = k
    t1 = w[ts, i1]
    tM = w[ts, iM]
    sl = 0.0
    su = 0.0
    nl = 0.0
    nu = 0.0
    A = 0.0
    B = 0.0
    C = 0.0
    D = 0.0
    for k in range(M):
        lo = w[ls, k]
        hi = w[us, k]
        t = w[ts, k]
        sl += lo
        su += hi
        nl += lo * t
        nu += hi * t
        A += lo * (t - t1)
        B += hi * (tM - t)
        C += hi * (t - t1)
        D += lo * (tM - t)
    A /= sl
    B /= su
    C /= su
    D /= sl
    delta = su - sl
    dg = sl * A + su * B
    dh = su * C + sl * D
    # B/dg <= 1/su, A/dg <= 1/sl, ...: these ratios cannot overflow.
    bg = B / dg if dg > 0.0 else 0.0
    ag = A / dg if dg > 0.0 else 0.0
    dd = D / dh if dh > 0.0 else 0.0
    ch = C / dh if dh > 0.0 else 0.0
    G = delta * A * bg
    H = delta * D * ch
    gA = delta * su * bg * bg
    gB = delta * sl * ag * ag
    hC = delta * sl * dd * dd
    hD = delta * su * ch * ch
    return i1, iM, sl, su, nl / sl, nu / su, G, H, gA, gB, hC, hD


# Below this ratio sum(f_lo)/sum(f_hi) the Wu–Mendel slopes overflow (they grow like 1/sum(f_lo)):
# the lower firing is then treated as underflowed, as in the exact methods' fallback.
_WM_LOWER_FLOOR = 1e-250


@_helper
def _wu_mendel_floor(M, w, ls, us):
    sl = 0.0
    su = 0.0
    for k in range(M):
        sl += w[ls, k]
        su += w[us, k]
    if sl <= _WM_LOWER_FLOOR * su:
        for k in range(M):
            w[ls, k] = w[us, k]


@_helper
def _wu_mendel_bounds_at(M, w, ts, ls, us):
    i1, iM, sl, su, a_lo, a_hi, G, H, gA, gB, hC, hD = _wu_mendel_parts(M, w, ts, ls, us)
    yl_hi = min(a_lo, a_hi)
    yr_lo = max(a_lo, a_hi)
    return yl_hi - G, yl_hi, yr_lo, yr_lo + H


@_helper
def _finish_wu_mendel(M, w, ts, ls, us, iw, order, phi, po):
    """Wu–Mendel bounds output and its exact gradient as phi; returns (y, y_l, y_r).

    y is positively homogeneous of degree 1 and translation-equivariant in theta, so its gradient
    satisfies y = theta^T phi and sum(phi) = 1 (Euler), the two properties (17) asks of phi.
    """
    i1, iM, sl, su, a_lo, a_hi, G, H, gA, gB, hC, hD = _wu_mendel_parts(M, w, ts, ls, us)
    y_l = min(a_lo, a_hi) - 0.5 * G
    y_r = max(a_lo, a_hi) + 0.5 * H
    # y = (a_lo + a_hi)/2 + (H - G)/4 (min + max = a_lo + a_hi). Differentiate with
    # dA_k = l_k/S_l - [k = 1], dB_k = [k = M] - u_k/S_u, dC_k = u_k/S_u - [k = 1],
    # dD_k = [k = M] - l_k/S_l; at k = 1 and k = M the two terms are combined into sums over the
    # other rules, because dH/dC (say) can be huge exactly when they cancel.
    l1 = 0.0
    u1 = 0.0
    lM = 0.0
    uM = 0.0
    for k in range(M):
        if k != i1:
            l1 += w[ls, k]
            u1 += w[us, k]
        if k != iM:
            lM += w[ls, k]
            uM += w[us, k]
    for k in range(M):
        lo = w[ls, k] / sl
        hi = w[us, k] / su
        dA = -l1 / sl if k == i1 else lo
        dC = -u1 / su if k == i1 else hi
        dB = uM / su if k == iM else -hi
        dD = lM / sl if k == iM else -lo
        if k == i1 and k == iM:
            # Only when all theta are equal (then G = H = 0 and all slopes vanish).
            dB = 0.0
            dD = 0.0
        phi[po + iw[order, k]] = 0.5 * (lo + hi) + 0.25 * (hC * dC + hD * dD - gA * dA - gB * dB)
    y = 0.0
    for k in range(M):
        y += phi[po + iw[order, k]] * w[ts, k]
    return y, y_l, y_r


@_helper
def _reduce_prepared(M, w, ts, ls, us, sfx, iw, order, method, degenerate, phi, po):
    """Type reduction of gathered data; returns (y, y_l, y_r, k_l, k_r).

    A real call, not inlined: it holds every method's switch-point search, and inlining it into
    each public kernel and controller made each of them take a minute to compile. The hot path
    (the exact method with distinct consequents) and Nie-Tan do not come here.
    """
    if method == METHOD_NIE_TAN:
        y = _finish_nie_tan(M, w, ts, ls, us, iw, order, phi, po)
        return y, y, y, SWITCH_NONE, SWITCH_NONE
    if method == METHOD_WU_MENDEL:
        _wu_mendel_floor(M, w, ls, us)
        y, yl, yr = _finish_wu_mendel(M, w, ts, ls, us, iw, order, phi, po)
        return y, yl, yr, SWITCH_NONE, SWITCH_NONE
    # Tiny (positive) lower firing: every weighted average gets its own scale. (After the
    # fallbacks the lower firing equals the upper one, whose largest value is about 1.)
    slow = False if degenerate else not _sum_lower(M, w, ls) >= _FAST_MIN
    if degenerate or w[ts, 0] == w[ts, M - 1]:
        # Every switch point gives the same value; pick the canonical one.
        kl = 0
        kr = 0
    else:
        if method == METHOD_EXACT:
            kl, kr, _, _, _, _ = _switch_exact(M, w, ts, ls, us, sfx, 0, 0, iw, order, False)
        elif method == METHOD_KM:
            kl, kr = _switch_km(M, w, ts, ls, us)
        elif method == METHOD_EKM:
            kl, kr = _switch_ekm(M, w, ts, ls, us)
        elif method == METHOD_EIASC:
            kl, kr = _switch_eiasc(M, w, ts, ls, us)
        else:
            raise ValueError("method must be one of METHOD_EXACT, METHOD_KM, METHOD_EKM, "
                             "METHOD_EIASC, METHOD_NIE_TAN, METHOD_WU_MENDEL (0..5)")
        if slow or method != METHOD_EXACT:
            kl = _settle(M, w, ts, ls, us, kl, True, slow)
            kr = _settle(M, w, ts, ls, us, kr, False, slow)
    if slow:
        y, yl, yr = _finish_rescaled(M, w, ts, ls, us, iw, order, kl, kr, phi, po)
    else:
        y, yl, yr = _finish_switch(M, w, ts, ls, us, iw, order, kl, kr, phi, po)
    return y, yl, yr, kl, kr


@_helper
def _reduce(M, w, fl, fh, ts, ls, us, sfx, iw, order, method, phi, po, te):
    """Type reduction of firing in rule order, ``theta`` ordered (and scaled by 2^-te) for it."""
    if method == METHOD_EXACT and w[ts, 0] < w[ts, M - 1]:
        # The gather into sorted order is fused into the suffix pass.
        kl, kr, nl, dl, nr, dr = _switch_exact(M, w, ts, ls, us, sfx, fl, fh, iw, order, True)
        # The suffix sum of the lower firing at 0 is its total: the fast path needs >= 2^-500.
        if w[sfx + 1, 0] >= _FAST_MIN:
            y = _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po)
            y, yl, yr = y, nl / dl, nr / dr
        else:
            degenerate = _fix_degenerate(M, w, ls, us)
            y, yl, yr, kl, kr = _reduce_prepared(M, w, ts, ls, us, sfx, iw, order, method,
                                                 degenerate, phi, po)
    else:
        _gather(M, w, fl, fh, ls, us, iw, order)
        degenerate = _fix_degenerate(M, w, ls, us)
        if method == METHOD_NIE_TAN:
            # inline: the cheapest method would pay a call's fixed cost in full
            y = _finish_nie_tan(M, w, ts, ls, us, iw, order, phi, po)
            yl, yr, kl, kr = y, y, SWITCH_NONE, SWITCH_NONE
        else:
            y, yl, yr, kl, kr = _reduce_prepared(M, w, ts, ls, us, sfx, iw, order, method,
                                                 degenerate, phi, po)
    if te != 0:
        y = math.ldexp(y, te)
        yl = math.ldexp(yl, te)
        yr = math.ldexp(yr, te)
    return y, yl, yr, kl, kr


# --------------------------------------------------------------------------------------------
# Public kernels
# --------------------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy")
def type_reduce(theta, f_lo, f_hi, method, phi_out):
    """Centre-of-sets type reduction of given firing intervals.

    Parameters
    ----------
    theta : float64 (M,)
        Consequent centroids.
    f_lo, f_hi : float64 (M,)
        Firing interval, ``0 <= f_lo <= f_hi`` (not modified).
    method : int
        One of the ``METHOD_*`` constants.
    phi_out : float64 (M,)
        Written with the regressor phi of equation (17).

    Returns
    -------
    (y, y_l, y_r, k_l, k_r) : (float, float, float, int, int)
        Output ``y = theta^T phi``, the type-reduced interval and the switch points
        (:data:`SWITCH_NONE` for the approximations).
    """
    M = theta.shape[0]
    w = np.empty((N_WORK_ROWS, M + 1))
    iw = w.view(np.int64)
    # Type reduction is invariant to a common factor: scale by a power of two that brings the
    # largest firing to [0.5, 2]. Scaling up is exact, even for subnormal firing; scaling down
    # (only for firing above 2, not a membership grade) could round subnormal values.
    fmax = 0.0
    for r in range(M):
        fmax = max(fmax, f_hi[r])
    ex = -math.frexp(fmax)[1] if fmax > 0.0 and fmax < np.inf else 0
    if ex == -1 or ex == -2:
        ex = 0
    for r in range(M):
        w[_R_FL, r] = math.ldexp(f_lo[r], ex)
        w[_R_FH, r] = math.ldexp(f_hi[r], ex)
    te = _order_for(theta, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    return _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method,
                   phi_out, 0, te)


@njit(cache=True, error_model="numpy")
def wu_mendel_bounds(theta, f_lo, f_hi):
    """Wu–Mendel (2002) uncertainty bounds of the type-reduced interval.

    Parameters
    ----------
    theta : float64 (M,)
        Consequent centroids.
    f_lo, f_hi : float64 (M,)
        Firing interval, ``0 <= f_lo <= f_hi``.

    Returns
    -------
    (y_l_lower, y_l_upper, y_r_lower, y_r_upper) : tuple of float
        ``y_l_lower <= y_l <= y_l_upper`` and ``y_r_lower <= y_r <= y_r_upper``.
    """
    M = theta.shape[0]
    w = np.empty((3, M))
    fmax = 0.0
    for k in range(M):
        fmax = max(fmax, f_hi[k])
    if not fmax > 0.0:
        fmax = 1.0
    for k in range(M):
        w[0, k] = theta[k]
        w[1, k] = f_lo[k] / fmax
        w[2, k] = f_hi[k] / fmax
    _fix_degenerate(M, w, 1, 2)
    _wu_mendel_floor(M, w, 1, 2)
    return _wu_mendel_bounds_at(M, w, 0, 1, 2)


@_inline
def _it2_into(x, kinds, mf, rules, theta, method, phi_out, work):
    M = rules.shape[0]
    w = _rows(work, _work_width(kinds.shape[0], kinds.shape[1], M))
    iw = w.view(np.int64)
    te = _order_for(theta, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    _firing_scaled_into(x, 0, kinds, mf, rules, w, _R_FL, _R_FH, iw, _R_ODO)
    return _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method,
                   phi_out, 0, te)


@njit(cache=True, error_model="numpy")
def it2_full(x, kinds, mf, rules, theta, method, phi_out, work=None):
    """Full result for one input vector: y, [y_l, y_r], switch points and phi (17).

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds, mf, rules : arrays
        Packed system (see the module docstring).
    theta : float64 (M,)
        Consequent centroids.
    method : int
        One of ``METHOD_*``.
    phi_out : float64 (M,)
        Written with phi of equation (17).
    work : float64 array, optional
        Caller-owned scratch: :func:`it2_work` (fastest) or flat with at least
        :func:`it2_work_size` words; contents are overwritten. With it the call allocates
        nothing; without it, it allocates the scratch.

    Returns
    -------
    (y, y_l, y_r, k_l, k_r) : (float, float, float, int, int)
    """
    w = _scratch(work, kinds, rules)
    return _it2_into(x, kinds, mf, rules, theta, method, phi_out, w)


@njit(cache=True, error_model="numpy")
def it2_output(x, kinds, mf, rules, theta, method, phi_out, work=None):
    """Output y of equation (17) for one input vector; writes the regressor phi into phi_out.

    The kernel the approximators (18) call inside the controller's right-hand side. With
    ``work`` it neither allocates nor raises (for a valid method and a large enough ``work``).

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds : int64 (p, nmax)
        Kind of set j of input i (``KIND_UNCERTAIN_STD``, ``KIND_UNCERTAIN_MEAN``,
        ``KIND_TRAPEZOID``, ``KIND_NONE``).
    mf : float64 (p, nmax, N_MF_PARAMS)
        Set parameters (module docstring).
    rules : int64 (M, p)
        The set index used by each input in each rule.
    theta : float64 (M,)
        Consequent centroids (the adaptive parameters).
    method : int
        One of ``METHOD_*``.
    phi_out : float64 (M,)
        Output buffer for phi = (xi_l + xi_r)/2.
    work : float64 array, optional
        Caller-owned scratch: :func:`it2_work` (fastest), or flat with at least
        :func:`it2_work_size` = ``15 max(M + 1, p nmax)`` words; contents are overwritten.
        Without it every call allocates its scratch.

    Returns
    -------
    y : float
        ``theta^T phi`` = (y_l + y_r)/2, equation (17).
    """
    w = _scratch(work, kinds, rules)
    return _it2_into(x, kinds, mf, rules, theta, method, phi_out, w)[0]


@njit(cache=True, error_model="numpy", inline="always")
def it2_fire(x, kinds, mf, rules, work):
    """Firing interval of one input vector into ``work``, for :func:`it2_reduce_fired`.

    The first half of :func:`it2_output`: several systems that share premises (the same sets and
    rules) and differ only in their consequents need the firing once and one reduction each. The
    firing is stored divided by the largest upper firing (module docstring); the reductions read
    it and leave it in place.

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds, mf, rules : arrays
        Packed system (module docstring).
    work : float64 array
        Scratch as for :func:`it2_output`; it holds the firing afterwards.

    Returns
    -------
    log_scale : float
        The common factor removed: true firing = stored firing * exp(log_scale).
    """
    w = _rows(work, _work_width(kinds.shape[0], kinds.shape[1], rules.shape[0]))
    iw = w.view(np.int64)
    return _firing_scaled_into(x, 0, kinds, mf, rules, w, _R_FL, _R_FH, iw, _R_ODO)


@njit(cache=True, error_model="numpy", inline="always")
def it2_fire_extended(x_last, kinds, mf, rules, work):
    """Extend the firing :func:`it2_fire` left in ``work`` by one more input, in place.

    For a grid system whose first p - 1 inputs are those of the system just fired (the same sets,
    its rules the full grid in C order) and whose last input is new, the rule products are the
    earlier ones times the last input's grades: the p - 1 inputs' grades are not evaluated again.
    The result is bit for bit that of :func:`it2_fire` on the whole input vector. The caller
    checks the precondition once with :func:`is_grid_extension`; nothing is checked here.

    Parameters
    ----------
    x_last : float
        The value of the last input.
    kinds, mf, rules : arrays
        The packed p-input system.
    work : float64 array
        The scratch :func:`it2_fire` wrote for the (p - 1)-input system; it must be wide enough
        for this one (:func:`it2_work_rows` of the wider system).

    Returns
    -------
    log_scale : float
        The common factor the last input adds (log of its largest upper grade).
    """
    M = rules.shape[0]
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    w = _rows(work, _work_width(p, nmax, M))
    # The scaling of _scaled_grades for the last input, written out: a helper shared by both
    # (inlined per input) made the batch kernels up to 20 % slower (bench_fuzzy, 9 rules).
    base = (p - 1) * nmax
    m = -np.inf
    n = 0
    for j in range(nmax):
        k = kinds[p - 1, j]
        if k >= 0:
            n += 1
            a, b = _set_log_grades(kinds, mf, p - 1, j, x_last)
            w[_R_GL, base + j] = a
            w[_R_GU, base + j] = b
            if b > m:
                m = b
    for j in range(n):
        if m == -np.inf:
            w[_R_GL, base + j] = 0.0
            w[_R_GU, base + j] = 0.0
        else:
            w[_R_GL, base + j] = math.exp(w[_R_GL, base + j] - m)
            w[_R_GU, base + j] = math.exp(w[_R_GU, base + j] - m)
    # backwards, so that no earlier product is overwritten before it is read
    for r in range(M // n - 1, -1, -1):
        lo = w[_R_FL, r]
        hi = w[_R_FH, r]
        for c in range(n - 1, -1, -1):
            w[_R_FL, r * n + c] = lo * w[_R_GL, base + c]
            w[_R_FH, r * n + c] = hi * w[_R_GU, base + c]
    return m


def _is_c_grid(kinds, rules) -> bool:
    """Whether every input's sets come first (padding last) and ``rules`` is their full grid in
    C order (last input fastest), the order :func:`fahv.fuzzy.system.grid_system` builds."""
    kinds = np.asarray(kinds)
    rules = np.asarray(rules)
    counts = []
    for row in kinds:
        n = int(np.sum(row >= 0))
        if n == 0 or np.any(row[:n] < 0):
            return False
        counts.append(n)
    grid = np.array(np.unravel_index(np.arange(int(np.prod(counts))), counts)).T
    return rules.shape == grid.shape and bool(np.array_equal(rules, grid))


def is_grid_extension(kinds_a, mf_a, rules_a, kinds_b, mf_b, rules_b) -> bool:
    """Whether system b is system a with one more input (the precondition of
    :func:`it2_fire_extended`).

    True when both rule bases are full grids in C order, b's first inputs have exactly a's sets,
    and b has one input more.

    Parameters
    ----------
    kinds_a, mf_a, rules_a : arrays
        The packed system fired first.
    kinds_b, mf_b, rules_b : arrays
        The packed system with one more input.

    Returns
    -------
    bool
    """
    ka, kb = np.asarray(kinds_a), np.asarray(kinds_b)
    ma, mb = np.asarray(mf_a), np.asarray(mf_b)
    if kb.ndim != 2 or ka.ndim != 2 or kb.shape != (ka.shape[0] + 1, ka.shape[1]):
        return False
    if not (np.array_equal(kb[:-1], ka) and mb.shape[1:] == ma.shape[1:]
            and np.array_equal(mb[:-1], ma)):
        return False
    return _is_c_grid(ka, rules_a) and _is_c_grid(kb, rules_b)


@njit(cache=True, error_model="numpy", inline="always")
def it2_reduce_fired(kinds, rules, theta, method, phi_out, work):
    """Type reduction (17) of the firing :func:`it2_fire` left in ``work``, for consequents
    ``theta``.

    ``it2_fire`` then ``it2_reduce_fired`` gives bit for bit the result of :func:`it2_full` on
    the same input; ``it2_reduce_fired`` may be called again with other consequents.

    Parameters
    ----------
    kinds, rules : arrays
        The packed system ``it2_fire`` was called with.
    theta : float64 (M,)
        Consequent centroids.
    method : int
        One of ``METHOD_*``.
    phi_out : float64 (M,)
        Written with phi of equation (17).
    work : float64 array
        The scratch ``it2_fire`` wrote.

    Returns
    -------
    (y, y_l, y_r, k_l, k_r) : (float, float, float, int, int)
    """
    M = rules.shape[0]
    w = _rows(work, _work_width(kinds.shape[0], kinds.shape[1], M))
    iw = w.view(np.int64)
    te = _order_for(theta, method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    return _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER, method, phi_out,
                   0, te)


@njit(cache=True, error_model="numpy")
def _batch(X, kinds, mf, rules, theta, method, y_out, yl_out, yr_out, kl_out, kr_out, phi_out,
           full, per_row):
    B = X.shape[0]
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    M = rules.shape[0]
    w = np.empty((N_WORK_ROWS, _work_width(p, nmax, M)))
    iw = w.view(np.int64)
    # Flat views made once per batch.
    xv = np.ascontiguousarray(X).reshape(B * p)
    phi = phi_out.reshape(B * M)
    te = 0
    if not per_row:
        # theta is the same for every row: sort it once.
        te = _order_for(theta[0], method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
    for b in range(B):
        if per_row:
            te = _order_for(theta[b], method, w, _R_TS, iw, _R_ORDER, _R_SA, _R_MERGE)
        _firing_scaled_into(xv, b * p, kinds, mf, rules, w, _R_FL, _R_FH, iw, _R_ODO)
        y, yl, yr, kl, kr = _reduce(M, w, _R_FL, _R_FH, _R_TS, _R_LS, _R_US, _R_SA, iw, _R_ORDER,
                                    method, phi, b * M, te)
        y_out[b] = y
        if full:
            yl_out[b] = yl
            yr_out[b] = yr
            kl_out[b] = kl
            kr_out[b] = kr


@njit(cache=True, error_model="numpy")
def it2_output_batch(X, kinds, mf, rules, theta, method, y_out, phi_out):
    """Batch of inputs: y and phi for every row of ``X``; ``theta`` is sorted once.

    Parameters
    ----------
    X : float64 (B, p)
        One input vector per row.
    kinds, mf, rules : arrays
        Packed system, as :func:`it2_output`.
    theta : float64 (M,)
        Consequent centroids.
    method : int
        One of ``METHOD_*``.
    y_out : float64 (B,)
        Written.
    phi_out : float64 (B, M), C-contiguous
        Written (row b is phi of equation (17) at ``X[b]``).
    """
    dummy_f = np.empty(0)
    dummy_i = np.empty(0, np.int64)
    _batch(X, kinds, mf, rules, theta.reshape(1, -1), method, y_out, dummy_f, dummy_f, dummy_i,
           dummy_i, phi_out, False, False)


@njit(cache=True, error_model="numpy")
def it2_full_batch(X, kinds, mf, rules, theta, method, y_out, yl_out, yr_out, kl_out, kr_out,
                   phi_out):
    """Batch of inputs with the full result: y, y_l, y_r, k_l, k_r (all (B,)) and phi (B, M).

    Parameters
    ----------
    X : float64 (B, p)
        One input vector per row.
    kinds, mf, rules : arrays
        Packed system, as :func:`it2_output`.
    theta : float64 (M,)
        Consequent centroids, sorted once for the batch.
    method : int
        One of ``METHOD_*``.
    y_out, yl_out, yr_out : float64 (B,)
        Written with y, y_l, y_r.
    kl_out, kr_out : int64 (B,)
        Written with the switch points.
    phi_out : float64 (B, M), C-contiguous
        Written with phi of equation (17).
    """
    _batch(X, kinds, mf, rules, theta.reshape(1, -1), method, y_out, yl_out, yr_out, kl_out,
           kr_out, phi_out, True, False)


@njit(cache=True, error_model="numpy")
def it2_full_batch_rows(X, kinds, mf, rules, theta_rows, method, y_out, yl_out, yr_out, kl_out,
                        kr_out, phi_out):
    """As :func:`it2_full_batch` with one ``theta`` per row (first-order TSK consequents).

    Parameters
    ----------
    X : float64 (B, p)
        One input vector per row.
    kinds, mf, rules : arrays
        Packed system, as :func:`it2_output`.
    theta_rows : float64 (B, M), C-contiguous
        Row b holds the consequents of every rule at ``X[b]``.
    method : int
        One of ``METHOD_*``.
    y_out, yl_out, yr_out : float64 (B,)
        Written with y, y_l, y_r.
    kl_out, kr_out : int64 (B,)
        Written with the switch points.
    phi_out : float64 (B, M), C-contiguous
        Written with phi of equation (17).
    """
    _batch(X, kinds, mf, rules, theta_rows, method, y_out, yl_out, yr_out, kl_out, kr_out,
           phi_out, True, True)
