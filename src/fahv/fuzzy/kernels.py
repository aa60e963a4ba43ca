"""Compiled kernels of the interval type-2 fuzzy logic system (SPEC section 3, paper section IV).

Everything here is ``@njit(cache=True)`` so that the controller's compiled code can call it inside
its right-hand side; the single-input kernels neither allocate nor touch reference counts. The
packed representation of a system is three arrays:

``kinds`` : int64 (p, nmax)
    Kind of set ``j`` of input ``i``: :data:`KIND_UNCERTAIN_STD`, :data:`KIND_UNCERTAIN_MEAN`,
    or :data:`KIND_NONE` for padding when inputs have different numbers of sets.
``mf`` : float64 (p, nmax, 4)
    Kind 0: ``[c, c, s_lo, s_hi]``, upper MF ``exp(-(x - c)^2 / (2 s_hi^2))``, lower MF the
    same with ``s_lo <= s_hi``. Kind 1: ``[c1, c2, s, s]``, means in ``[c1, c2]``, upper MF 1
    between them and the one-sided Gaussians outside, lower MF the smaller of the two Gaussians.
    Column 2 is the spread of the lower MF and column 3 that of the upper MF for both kinds.
``rules`` : int64 (M, p)
    The set index used by each input in each rule.

Type reduction is centre-of-sets with crisp consequent centroids ``theta`` (M,). The paper writes
the defuzzified output as equation (17),

    y = (y_l + y_r) / 2 = theta^T (xi_l + xi_r) / 2 = theta^T phi(x),

with ``xi_l``, ``xi_r`` the firing vectors normalised at the left and right switch points. All
kernels return ``phi`` (the regressor of the adaptive laws) and ``y = theta^T phi``.

Switch points are counts in ascending-``theta`` order (Mendel's L and R): ``y_l`` uses the upper
firing for the ``k_l`` rules with the smallest ``theta`` and the lower firing for the rest;
``y_r`` uses the lower firing for the ``k_r`` smallest and the upper firing for the rest. The
approximations (Nie–Tan, Wu–Mendel) have no switch points and report :data:`SWITCH_NONE`.

Conventions shared by every method (SPEC section 3, edge cases):

* Firing is computed with a common factor removed (per input, the largest upper grade is scaled
  to 1; explicit rule lists fall back to log-domain firing). Type reduction is invariant to a
  common factor, and this keeps inputs far outside the sets from underflowing every firing to 0:
  far away, the nearest rule takes over.
* If the lower firing is 0 for every rule, it is replaced by the upper firing (the system is then
  the type-1 weighted average with the upper firing); nothing divides by 0. If the upper firing
  is 0 everywhere too (only possible for firing passed to :func:`type_reduce`), every rule is
  treated as fully fired. Wu–Mendel also applies the first fallback when sum(f_lo) is below
  1e-250 sum(f_hi), where its slopes would overflow.
* Ties: only boundaries between distinct ``theta`` values are switch-point candidates; on equal
  values the lowest switch point wins. If all ``theta`` are equal (``theta = 0`` at start-up),
  ``k_l = k_r = 0``, so ``phi = (f_lo / sum f_lo + f_hi / sum f_hi) / 2`` for every exact
  method. Where the optimum is attained at two switch points (zero-width firing intervals) the
  exact methods may pick different ones; ``y_l``, ``y_r`` and ``y`` are the same.
* Inputs must be finite (NaN propagates to the output; nothing raises inside a right-hand side).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array

__all__ = [
    "METHOD_EXACT", "METHOD_KM", "METHOD_EKM", "METHOD_EIASC", "METHOD_NIE_TAN",
    "METHOD_WU_MENDEL", "N_METHODS", "KIND_NONE", "KIND_UNCERTAIN_STD", "KIND_UNCERTAIN_MEAN",
    "SWITCH_NONE", "membership_grades", "firing_interval", "firing_interval_scaled",
    "type_reduce", "wu_mendel_bounds", "it2_output", "it2_full", "it2_output_batch",
    "it2_full_batch",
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

SWITCH_NONE = -1

# Insertion sort is stable and allocation-free; beyond this size a stable mergesort wins.
_INSERTION_SORT_MAX = 48

# Implementation note. The hot path passes one flat float64 scratch buffer ``w`` (and one int64
# buffer ``iw``) with integer offsets instead of slicing views, and the private helpers, which never
# allocate, are compiled without numba's reference counting (``_nrt=False``): every array view and
# every array argument of an NRT function costs a pair of atomic reference-count operations, which
# dominated the call time (several hundred ns per call before this). error_model="numpy" gives
# IEEE division (no zero checks, no exceptions from inside a right-hand side).
_helper = njit(cache=True, _nrt=False, error_model="numpy", fastmath=False)

# The single-input kernels keep their scratch (about 11 M + 2 p nmax words) on the stack: no
# allocation and no reference counting. 32768 words (256 KiB) allow about 2900 rules; larger
# systems go through the batch kernels, which use the heap.
_STACK_MAX_WORDS = 32768


def _make_stack_empty(dtype):
    """An intrinsic ``n -> 1-D array`` on the caller's stack frame (valid until it returns)."""
    arrty = types.Array(dtype, 1, "C")

    @intrinsic
    def stack_empty(typingctx, n):
        def codegen(context, builder, signature, args):
            llty = context.get_value_type(dtype)
            ptr = builder.alloca(llty, size=args[0])
            ary = make_array(arrty)(context, builder)
            itemsize = context.get_constant(types.intp, context.get_abi_sizeof(llty))
            populate_array(ary, data=ptr, shape=cgutils.pack_array(builder, [args[0]]),
                           strides=cgutils.pack_array(builder, [itemsize]), itemsize=itemsize,
                           meminfo=None)
            return ary._getvalue()
        return arrty(types.intp), codegen
    return stack_empty


_stack_f64 = _make_stack_empty(types.float64)
_stack_i64 = _make_stack_empty(types.int64)


# --------------------------------------------------------------------------------------------
# Membership and firing
# --------------------------------------------------------------------------------------------

@_helper
def _log_grades(kind, c1, c2, s_lo, s_hi, xi):
    """(log lower grade, log upper grade) of one set at ``xi``."""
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


@njit(cache=True, error_model="numpy", fastmath=False)
def membership_grades(x, kinds, mf, g_lo, g_hi):
    """Lower and upper membership grades of every set, unscaled.

    Parameters
    ----------
    x : float64 (p,)
    kinds, mf : packed sets (see module docstring)
    g_lo, g_hi : float64 (p, nmax), written; padding entries are set to 0.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    for i in range(p):
        for j in range(nmax):
            k = kinds[i, j]
            if k < 0:
                g_lo[i, j] = 0.0
                g_hi[i, j] = 0.0
            else:
                a, b = _log_grades(k, mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3], x[i])
                g_lo[i, j] = math.exp(a)
                g_hi[i, j] = math.exp(b)


@_helper
def _scaled_grades(xv, xo, kinds, mf, w):
    """Grades with the largest upper grade of each input scaled to 1, into ``w[0:2 p nmax]``.

    Lower grade of set j of input i at ``i*nmax + j``, upper at ``p*nmax + i*nmax + j``; the input
    is ``xv[xo:xo + p]``. Returns the total log scale removed.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    off = p * nmax
    gl = w[:off]
    gu = w[off:2 * off]
    x = xv[xo:xo + p]
    log_scale = 0.0
    for i in range(p):
        m = -np.inf
        base = i * nmax
        xi = x[i]
        for j in range(nmax):
            k = kinds[i, j]
            if k >= 0:
                a, b = _log_grades(k, mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3], xi)
                gl[base + j] = a
                gu[base + j] = b
                if b > m:
                    m = b
        for j in range(nmax):
            if kinds[i, j] >= 0:
                gl[base + j] = math.exp(gl[base + j] - m)
                gu[base + j] = math.exp(gu[base + j] - m)
        log_scale += m
    return log_scale


@_helper
def _log_firing(xv, xo, kinds, mf, rules, w, fl, fh):
    """Firing from per-rule log sums, scaled by the largest upper firing; returns the log scale.

    The rare path for explicit rule lists whose scaled products still underflow.
    """
    M = rules.shape[0]
    p = rules.shape[1]
    lmax = -np.inf
    for r in range(M):
        sl = 0.0
        su = 0.0
        for i in range(p):
            j = rules[r, i]
            a, b = _log_grades(kinds[i, j], mf[i, j, 0], mf[i, j, 1], mf[i, j, 2], mf[i, j, 3],
                               xv[xo + i])
            sl += a
            su += b
        w[fl + r] = sl
        w[fh + r] = su
        if su > lmax:
            lmax = su
    for r in range(M):
        w[fl + r] = math.exp(w[fl + r] - lmax)
        w[fh + r] = math.exp(w[fh + r] - lmax)
    return lmax


@_helper
def _grid_products(kinds, rules, w, fl, fh, iw, io):
    """Products of a full grid in C order (last input fastest), one multiply per rule.

    Every row of ``rules`` is verified on the way and False is returned at the first row that is
    not the grid's (the caller then takes the general loop), so any rule list stays correct.
    p <= 3 runs on registers; larger p uses an odometer in ``iw[io:io + 2p]``.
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
        iw[io + p + i] = n
        iw[io + i] = 0
        total *= n
    if total != M:
        return False
    if p == 1:
        for r in range(M):
            if rules[r, 0] != r:
                return False
            w[fl + r] = w[r]
            w[fh + r] = w[off + r]
        return True
    if p == 2:
        n0 = iw[io + 2]
        n1 = iw[io + 3]
        r = 0
        for a in range(n0):
            la = w[a]
            ua = w[off + a]
            for b in range(n1):
                if rules[r, 0] != a or rules[r, 1] != b:
                    return False
                w[fl + r] = la * w[nmax + b]
                w[fh + r] = ua * w[off + nmax + b]
                r += 1
        return True
    if p == 3:
        n0 = iw[io + 3]
        n1 = iw[io + 4]
        n2 = iw[io + 5]
        gl = w[:off]
        gu = w[off:2 * off]
        fv = w[fl:fl + M]
        hv = w[fh:fh + M]
        r = 0
        for a in range(n0):
            la = gl[a]
            ua = gu[a]
            for b in range(n1):
                lab = la * gl[nmax + b]
                uab = ua * gu[nmax + b]
                for c in range(n2):
                    if rules[r, 0] != a or rules[r, 1] != b or rules[r, 2] != c:
                        return False
                    fv[r] = lab * gl[2 * nmax + c]
                    hv[r] = uab * gu[2 * nmax + c]
                    r += 1
        return True
    # p > 3: odometer over the first p - 1 inputs, registers for the last one.
    last = p - 1
    nl = iw[io + p + last]
    lbase = last * nmax
    r = 0
    while True:
        pl = 1.0
        pu = 1.0
        for i in range(last):
            idx = i * nmax + iw[io + i]
            pl *= w[idx]
            pu *= w[off + idx]
        for c in range(nl):
            for i in range(last):
                if rules[r, i] != iw[io + i]:
                    return False
            if rules[r, last] != c:
                return False
            w[fl + r] = pl * w[lbase + c]
            w[fh + r] = pu * w[off + lbase + c]
            r += 1
        i = last - 1
        while i >= 0:
            iw[io + i] += 1
            if iw[io + i] < iw[io + p + i]:
                break
            iw[io + i] = 0
            i -= 1
        if i < 0:
            return True


@_helper
def _firing_scaled_into(xv, xo, kinds, mf, rules, w, fl, fh, iw, io):
    """Scaled firing interval in rule order (product t-norm) at ``w[fl:]``, ``w[fh:]``.

    Uses ``w[0:2 p nmax]`` for the grades. Returns the log scale removed: true firing =
    scaled * exp(log_scale).
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    off = p * nmax
    log_scale = _scaled_grades(xv, xo, kinds, mf, w)
    M = rules.shape[0]
    if _grid_products(kinds, rules, w, fl, fh, iw, io):
        # A grid holds the rule built from every input's largest upper grade, firing 1 after the
        # scaling, so its upper firing cannot all underflow.
        return log_scale
    if True:
        for r in range(M):
            f1 = 1.0
            f2 = 1.0
            for i in range(p):
                idx = i * nmax + rules[r, i]
                f1 *= w[idx]
                f2 *= w[off + idx]
            w[fl + r] = f1
            w[fh + r] = f2
    fmax = 0.0
    for r in range(M):
        fmax = max(fmax, w[fh + r])
    if not fmax > 1e-200:
        # An explicit rule list without the rule at scale 1, far from the sets: redo the firing in
        # the log domain, so that the largest upper firing is 1 and 1/sum(f) cannot overflow.
        log_scale = _log_firing(xv, xo, kinds, mf, rules, w, fl, fh)
    return log_scale


@njit(cache=True, error_model="numpy", fastmath=False)
def firing_interval(x, kinds, mf, rules, f_lo, f_hi):
    """Firing interval ``[f_lo, f_hi]`` of every rule: products of lower and upper grades.

    The textbook values (paper section IV), which may underflow to 0 far from the sets.

    Parameters
    ----------
    x : float64 (p,)
    kinds, mf, rules : packed system (see module docstring)
    f_lo, f_hi : float64 (M,), written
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


@njit(cache=True, error_model="numpy", fastmath=False)
def firing_interval_scaled(x, kinds, mf, rules, f_lo, f_hi):
    """Firing interval divided by a common factor so that it cannot all underflow.

    Returns ``log_scale`` with ``true firing = f * exp(log_scale)``. Type reduction is invariant to
    the common factor; this is the firing that :func:`it2_output` reduces.
    """
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    M = rules.shape[0]
    G = 2 * p * nmax
    w = np.empty(G + 2 * M)
    iw = np.empty(2 * p, np.int64)
    s = _firing_scaled_into(x, 0, kinds, mf, rules, w, G, G + M, iw, 0)
    for r in range(M):
        f_lo[r] = w[G + r]
        f_hi[r] = w[G + M + r]
    return s


# --------------------------------------------------------------------------------------------
# Sorting and preparation
# --------------------------------------------------------------------------------------------

@_helper
def _sort_theta(theta, w, ts, iw, order, ws, io):
    """Stable ascending sort into ``w[ts:ts+M]`` (values) and ``iw[order:order+M]`` (permutation).

    Insertion sort on the values themselves (no indirect loads) for small M, the controller's case;
    a bottom-up merge sort otherwise, with scratch ``w[ws:ws+M]`` and ``iw[io:io+M]``.
    """
    M = theta.shape[0]
    if M <= _INSERTION_SORT_MAX:
        # Views are free here (no reference counting) and let LLVM drop the negative-index
        # wraparound checks in the inner loop.
        tv = w[ts:ts + M]
        ov = iw[order:order + M]
        for i in range(M):
            v = theta[i]
            j = i
            while j > 0:
                u = tv[j - 1]
                if not u > v:
                    break
                tv[j] = u
                ov[j] = ov[j - 1]
                j -= 1
            tv[j] = v
            ov[j] = i
        return
    # Insertion-sort runs of _INSERTION_SORT_MAX, then merge runs pairwise (stable: ties take the
    # left run first).
    run = _INSERTION_SORT_MAX
    for s in range(0, M, run):
        e = min(s + run, M)
        for i in range(s, e):
            v = theta[i]
            j = i - 1
            while j >= s and w[ts + j] > v:
                w[ts + j + 1] = w[ts + j]
                iw[order + j + 1] = iw[order + j]
                j -= 1
            w[ts + j + 1] = v
            iw[order + j + 1] = i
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
                if a < mid and (b >= hi or w[src_v + a] <= w[src_v + b]):
                    w[dst_v + k] = w[src_v + a]
                    iw[dst_i + k] = iw[src_i + a]
                    a += 1
                else:
                    w[dst_v + k] = w[src_v + b]
                    iw[dst_i + k] = iw[src_i + b]
                    b += 1
        src_v, dst_v = dst_v, src_v
        src_i, dst_i = dst_i, src_i
        src_in_w = not src_in_w
        width *= 2
    if not src_in_w:
        for k in range(M):
            w[ts + k] = w[ws + k]
            iw[order + k] = iw[io + k]


@_helper
def _needs_sort(method):
    return method == METHOD_EXACT or method == METHOD_KM or method == METHOD_EKM \
        or method == METHOD_EIASC


@_helper
def _order_for(theta, method, w, ts, iw, order, ws, io):
    """Sorted ``theta`` for the exact methods; the identity for the approximations.

    ``w[ws:ws+M]`` and ``iw[io:io+M]`` are scratch for the merge sort of large M.
    """
    M = theta.shape[0]
    if _needs_sort(method):
        _sort_theta(theta, w, ts, iw, order, ws, io)
    else:
        for k in range(M):
            iw[order + k] = k
            w[ts + k] = theta[k]


@_helper
def _gather(M, w, fl, fh, ls, us, iw, order):
    for k in range(M):
        r = iw[order + k]
        w[ls + k] = w[fl + r]
        w[us + k] = w[fh + r]


@_helper
def _fix_degenerate(M, w, ls, us):
    """Apply the underflow fallbacks in place; True when lower firing now equals upper firing.

    NaN firing is left alone so that it propagates to the output.
    """
    slo = 0.0
    shi = 0.0
    for k in range(M):
        slo += w[ls + k]
        shi += w[us + k]
    if shi == 0.0:
        # No rule fires at all: treat every rule as fully fired (a uniform phi).
        for k in range(M):
            w[ls + k] = 1.0
            w[us + k] = 1.0
        return True
    if slo == 0.0:
        # Lower firing underflowed everywhere: fall back to the upper firing (SPEC 3).
        for k in range(M):
            w[ls + k] = w[us + k]
        return True
    return False


# --------------------------------------------------------------------------------------------
# Switch points on sorted data: w[ts:] ascending, w[ls:] <= w[us:] in the same order
# --------------------------------------------------------------------------------------------

@_helper
def _switch_exact(M, w, ts, ls, us, sfx, fl, fh, iw, order, gather):
    """All M+1 candidate switch points by prefix and suffix sums; the exact minimiser/maximiser.

    Only boundaries between distinct ``theta`` values are candidates: inside a tie group the
    weighted average is monotone in the group's total weight, so its extremum is at an end.
    Candidates are compared as fractions by cross-multiplication (denominators are > 0) unless
    the firing is so small that the products could underflow, and the first best one is kept. With ``gather`` the firing is first gathered from rule order
    (``w[fl:]``, ``w[fh:]``) into sorted order. Returns (k_l, k_r, n_l, d_l, n_r, d_r).
    """
    n1 = M + 1
    # Views are free in these helpers and let LLVM drop the negative-index wraparound checks.
    tv = w[ts:ts + M]
    lv = w[ls:ls + M]
    uv = w[us:us + M]
    sa = w[sfx:sfx + n1]
    sb = w[sfx + n1:sfx + 2 * n1]
    sc = w[sfx + 2 * n1:sfx + 3 * n1]
    sd = w[sfx + 3 * n1:sfx + 4 * n1]
    a = 0.0
    b = 0.0
    c = 0.0
    d = 0.0
    sa[M] = 0.0
    sb[M] = 0.0
    sc[M] = 0.0
    sd[M] = 0.0
    if gather:
        fv = w[fl:fl + M]
        hv = w[fh:fh + M]
        ov = iw[order:order + M]
        for k in range(M - 1, -1, -1):
            r = ov[k]
            lo = fv[r]
            hi = hv[r]
            lv[k] = lo
            uv[k] = hi
            t = tv[k]
            a += lo * t
            b += lo
            c += hi * t
            d += hi
            sa[k] = a
            sb[k] = b
            sc[k] = c
            sd[k] = d
    else:
        for k in range(M - 1, -1, -1):
            lo = lv[k]
            hi = uv[k]
            t = tv[k]
            a += lo * t
            b += lo
            c += hi * t
            d += hi
            sa[k] = a
            sb[k] = b
            sc[k] = c
            sd[k] = d
    # Every denominator is >= sum(f_lo) = b (f_lo <= f_hi). Above 1e-100 the fractions can be
    # compared by cross-multiplication without underflow; below, divide.
    cross = b > 1e-100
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
        t = tv[k - 1]
        hi = uv[k - 1]
        lo = lv[k - 1]
        pu_t += hi * t
        pu += hi
        pl_t += lo * t
        pl += lo
        if k == M or t < tv[k]:
            nl = pu_t + sa[k]
            dl = pu + sb[k]
            nr = pl_t + sc[k]
            dr = pl + sd[k]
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


@_helper
def _value_left(M, w, ts, ls, us, k):
    n = 0.0
    d = 0.0
    for i in range(M):
        f = w[us + i] if i < k else w[ls + i]
        n += f * w[ts + i]
        d += f
    return n / d


@_helper
def _value_right(M, w, ts, ls, us, k):
    n = 0.0
    d = 0.0
    for i in range(M):
        f = w[ls + i] if i < k else w[us + i]
        n += f * w[ts + i]
        d += f
    return n / d


@_helper
def _count_le(M, w, ts, y):
    """Number of sorted theta <= y (the KM switch point for the current estimate)."""
    lo = 0
    hi = M
    while lo < hi:
        mid = (lo + hi) >> 1
        if w[ts + mid] <= y:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_helper
def _count_lt(M, w, ts, y):
    """Number of sorted theta < y."""
    lo = 0
    hi = M
    while lo < hi:
        mid = (lo + hi) >> 1
        if w[ts + mid] < y:
            lo = mid + 1
        else:
            hi = mid
    return lo


@_helper
def _clamp_hull(M, w, ts, y):
    """A weighted average lies in [theta_min, theta_max]; undo rounding that leaves it."""
    return min(max(y, w[ts]), w[ts + M - 1])


@_helper
def _polish(M, w, ts, ls, us, k, left):
    """KM fixed-point iterations from switch point ``k`` that stay exact in floating point.

    The switch point consistent with the estimate y is #(theta <= y). When y is exactly equal to
    a theta (rounding makes that common when one firing swamps another, or under ties), both ends
    of that tie group are consistent: both are evaluated and the better kept (the lower on a tie,
    which also makes the choice canonical). Iterations stop when the switch point repeats; the
    best switch point visited is returned, so rounding cannot make it cycle to a worse one.
    """
    y = _value_left(M, w, ts, ls, us, k) if left else _value_right(M, w, ts, ls, us, k)
    best_k = k
    best_y = y
    for _ in range(M + 2):
        yc = _clamp_hull(M, w, ts, y)
        klo = _count_lt(M, w, ts, yc)
        khi = _count_le(M, w, ts, yc)
        if klo == khi:
            k2 = klo
            y2 = _value_left(M, w, ts, ls, us, k2) if left else _value_right(M, w, ts, ls, us, k2)
        elif left:
            vlo = _value_left(M, w, ts, ls, us, klo)
            vhi = _value_left(M, w, ts, ls, us, khi)
            k2, y2 = (khi, vhi) if vhi < vlo else (klo, vlo)
        else:
            vlo = _value_right(M, w, ts, ls, us, klo)
            vhi = _value_right(M, w, ts, ls, us, khi)
            k2, y2 = (khi, vhi) if vhi > vlo else (klo, vlo)
        if (y2 < best_y) if left else (y2 > best_y):
            best_k = k2
            best_y = y2
        elif y2 == best_y and k2 < best_k:
            best_k = k2
        if k2 == k:
            break
        k = k2
        y = y2
    return best_k


@_helper
def _switch_km(M, w, ts, ls, us):
    """Karnik–Mendel: start from the mean firing, iterate to the consistent switch point."""
    n = 0.0
    d = 0.0
    for i in range(M):
        f = 0.5 * (w[ls + i] + w[us + i])
        n += f * w[ts + i]
        d += f
    k0 = _count_le(M, w, ts, _clamp_hull(M, w, ts, n / d))
    return _polish(M, w, ts, ls, us, k0, True), _polish(M, w, ts, ls, us, k0, False)


@_helper
def _switch_ekm(M, w, ts, ls, us):
    """Enhanced KM (Wu and Mendel 2009): tuned start, incremental sums."""
    scale = 0.0
    for i in range(M):
        scale += w[us + i]
    tiny = 1e-10 * scale
    # Left: rules below k use the upper firing.
    k = int(M / 2.4 + 0.5)
    a = 0.0
    b = 0.0
    for i in range(M):
        f = w[us + i] if i < k else w[ls + i]
        a += f * w[ts + i]
        b += f
    y = a / b
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, y))
        if k2 == k:
            break
        if k2 > k:
            for i in range(k, k2):
                dd = w[us + i] - w[ls + i]
                a += w[ts + i] * dd
                b += dd
        else:
            for i in range(k2, k):
                dd = w[us + i] - w[ls + i]
                a -= w[ts + i] * dd
                b -= dd
        k = k2
        if not b > tiny:
            # Cancellation in the running sum (tiny lower firing): recompute it.
            a = 0.0
            b = 0.0
            for i in range(M):
                f = w[us + i] if i < k else w[ls + i]
                a += f * w[ts + i]
                b += f
        y = a / b
    kl = k
    # Right: rules below k use the lower firing.
    k = int(M / 1.7 + 0.5)
    a = 0.0
    b = 0.0
    for i in range(M):
        f = w[ls + i] if i < k else w[us + i]
        a += f * w[ts + i]
        b += f
    y = a / b
    for _ in range(M + 2):
        k2 = _count_le(M, w, ts, _clamp_hull(M, w, ts, y))
        if k2 == k:
            break
        if k2 > k:
            for i in range(k, k2):
                dd = w[us + i] - w[ls + i]
                a -= w[ts + i] * dd
                b -= dd
        else:
            for i in range(k2, k):
                dd = w[us + i] - w[ls + i]
                a += w[ts + i] * dd
                b += dd
        k = k2
        if not b > tiny:
            a = 0.0
            b = 0.0
            for i in range(M):
                f = w[ls + i] if i < k else w[us + i]
                a += f * w[ts + i]
                b += f
        y = a / b
    kr = k
    # The incremental sums round; a final exact check settles ties and near-ties.
    return _polish(M, w, ts, ls, us, kl, True), _polish(M, w, ts, ls, us, kr, False)


@_helper
def _switch_eiasc(M, w, ts, ls, us):
    """Enhanced iterative algorithm with stop condition (Wu and Nie 2011)."""
    a0 = 0.0
    b0 = 0.0
    for i in range(M):
        a0 += w[ls + i] * w[ts + i]
        b0 += w[ls + i]
    # Left: move rules to the upper firing from the smallest theta up.
    a = a0
    b = b0
    k = 0
    while True:
        dk = w[us + k] - w[ls + k]
        a += w[ts + k] * dk
        b += dk
        k += 1
        if k >= M or a / b <= w[ts + k]:
            break
    kl = k
    # Right: move rules to the upper firing from the largest theta down.
    a = a0
    b = b0
    k = M
    while True:
        k -= 1
        dk = w[us + k] - w[ls + k]
        a += w[ts + k] * dk
        b += dk
        if k <= 0 or a / b >= w[ts + k - 1]:
            break
    kr = k
    # The incremental sums round; a final exact check settles ties and near-ties.
    return _polish(M, w, ts, ls, us, kl, True), _polish(M, w, ts, ls, us, kr, False)


# --------------------------------------------------------------------------------------------
# Outputs and regressor
# --------------------------------------------------------------------------------------------

@_helper
def _phi_divide(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po):
    y = 0.0
    for k in range(M):
        fl = w[us + k] if k < kl else w[ls + k]
        fr = w[ls + k] if k < kr else w[us + k]
        ph = 0.5 * (fl / dl) + 0.5 * (fr / dr)
        phi[po + iw[order + k]] = ph
        y += ph * w[ts + k]
    return y


@_helper
def _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po):
    """Write phi = (xi_l + xi_r)/2 (17) given the denominators D_l, D_r; returns theta^T phi.

    phi_k = cu us_k + cl ls_k with (cu, cl) constant on three segments of the sorted order.
    """
    if not (dl > 1e-300 and dr > 1e-300):
        # 1/(2D) would overflow for (sub)normal-tiny firing: divide instead.
        return _phi_divide(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po)
    il = 0.5 / dl
    ir = 0.5 / dr
    tv = w[ts:ts + M]
    lv = w[ls:ls + M]
    uv = w[us:us + M]
    ov = iw[order:order + M]
    pv = phi[po:po + M]
    k1 = min(kl, kr)
    k2 = max(kl, kr)
    y = 0.0
    for k in range(k1):
        ph = il * uv[k] + ir * lv[k]
        pv[ov[k]] = ph
        y += ph * tv[k]
    c = il + ir
    if kl < kr:
        for k in range(k1, k2):
            ph = c * lv[k]
            pv[ov[k]] = ph
            y += ph * tv[k]
    else:
        for k in range(k1, k2):
            ph = c * uv[k]
            pv[ov[k]] = ph
            y += ph * tv[k]
    for k in range(k2, M):
        ph = il * lv[k] + ir * uv[k]
        pv[ov[k]] = ph
        y += ph * tv[k]
    return y


@_helper
def _finish_switch(M, w, ts, ls, us, iw, order, kl, kr, phi, po):
    """phi and y at given switch points (17); returns (y, y_l, y_r)."""
    nl = 0.0
    dl = 0.0
    for k in range(kl):
        nl += w[us + k] * w[ts + k]
        dl += w[us + k]
    for k in range(kl, M):
        nl += w[ls + k] * w[ts + k]
        dl += w[ls + k]
    nr = 0.0
    dr = 0.0
    for k in range(kr):
        nr += w[ls + k] * w[ts + k]
        dr += w[ls + k]
    for k in range(kr, M):
        nr += w[us + k] * w[ts + k]
        dr += w[us + k]
    y = _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po)
    return y, nl / dl, nr / dr


@_helper
def _finish_nie_tan(M, w, ts, ls, us, iw, order, phi, po):
    """Nie–Tan: the type-1 weighted average with the mean firing (l + u)/2."""
    s = 0.0
    for k in range(M):
        s += w[ls + k] + w[us + k]
    inv = 1.0 / s
    y = 0.0
    for k in range(M):
        ph = (w[ls + k] + w[us + k]) * inv
        phi[po + iw[order + k]] = ph
        y += ph * w[ts + k]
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
        if w[ts + k] < w[ts + i1]:
            i1 = k
        if w[ts + k] > w[ts + iM]:
            iM = k
    t1 = w[ts + i1]
    tM = w[ts + iM]
    sl = 0.0
    su = 0.0
    nl = 0.0
    nu = 0.0
    A = 0.0
    B = 0.0
    C = 0.0
    D = 0.0
    for k in range(M):
        lo = w[ls + k]
        hi = w[us + k]
        t = w[ts + k]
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
        sl += w[ls + k]
        su += w[us + k]
    if sl <= _WM_LOWER_FLOOR * su:
        for k in range(M):
            w[ls + k] = w[us + k]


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
            l1 += w[ls + k]
            u1 += w[us + k]
        if k != iM:
            lM += w[ls + k]
            uM += w[us + k]
    for k in range(M):
        lo = w[ls + k] / sl
        hi = w[us + k] / su
        dA = -l1 / sl if k == i1 else lo
        dC = -u1 / su if k == i1 else hi
        dB = uM / su if k == iM else -hi
        dD = lM / sl if k == iM else -lo
        if k == i1 and k == iM:
            # Only when all theta are equal (then G = H = 0 and all slopes vanish).
            dB = 0.0
            dD = 0.0
        phi[po + iw[order + k]] = 0.5 * (lo + hi) + 0.25 * (hC * dC + hD * dD - gA * dA - gB * dB)
    y = 0.0
    for k in range(M):
        y += phi[po + iw[order + k]] * w[ts + k]
    return y, y_l, y_r


@_helper
def _reduce_prepared(M, w, ts, ls, us, sfx, iw, order, method, degenerate, phi, po):
    """Type reduction of gathered data; returns (y, y_l, y_r, k_l, k_r)."""
    if method == METHOD_NIE_TAN:
        y = _finish_nie_tan(M, w, ts, ls, us, iw, order, phi, po)
        return y, y, y, SWITCH_NONE, SWITCH_NONE
    if method == METHOD_WU_MENDEL:
        _wu_mendel_floor(M, w, ls, us)
        y, yl, yr = _finish_wu_mendel(M, w, ts, ls, us, iw, order, phi, po)
        return y, yl, yr, SWITCH_NONE, SWITCH_NONE
    if degenerate or w[ts] == w[ts + M - 1]:
        # Every switch point gives the same value; pick the canonical one.
        kl = 0
        kr = 0
    elif method == METHOD_EXACT:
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
    y, yl, yr = _finish_switch(M, w, ts, ls, us, iw, order, kl, kr, phi, po)
    return y, yl, yr, kl, kr


@_helper
def _reduce(M, w, fl, fh, ts, ls, us, sfx, iw, order, method, phi, po):
    """Type reduction of firing in rule order, ``theta`` already ordered for ``method``."""
    if method == METHOD_EXACT and w[ts] < w[ts + M - 1]:
        # The gather into sorted order is fused into the suffix pass.
        kl, kr, nl, dl, nr, dr = _switch_exact(M, w, ts, ls, us, sfx, fl, fh, iw, order, True)
        # The suffix sums at 0 are the totals: the fallbacks apply only if one of them is 0.
        if w[sfx + M + 1] > 0.0 and w[sfx + 3 * (M + 1)] > 0.0:
            y = _phi_segments(M, w, ts, ls, us, iw, order, kl, kr, dl, dr, phi, po)
            return y, nl / dl, nr / dr, kl, kr
    else:
        _gather(M, w, fl, fh, ls, us, iw, order)
    degenerate = _fix_degenerate(M, w, ls, us)
    return _reduce_prepared(M, w, ts, ls, us, sfx, iw, order, method, degenerate, phi, po)


@_helper
def _layout(p, nmax, M):
    """Offsets into the float scratch: grades, f_lo, f_hi, ts, ls, us, sfx, and its size.

    The int scratch holds the sort order (M), merge-sort scratch (M), then the grid odometer (2p).
    """
    fl = 2 * p * nmax
    fh = fl + M
    ts = fh + M
    ls = ts + M
    us = ls + M
    sfx = us + M
    return fl, fh, ts, ls, us, sfx, sfx + 4 * (M + 1)


# --------------------------------------------------------------------------------------------
# Public kernels
# --------------------------------------------------------------------------------------------

@njit(cache=True, error_model="numpy", fastmath=False)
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
    fl, fh, ts, ls, us, sfx, size = _layout(0, 0, M)
    w = np.empty(size)
    iw = np.empty(2 * M, np.int64)
    # Type reduction is invariant to a common factor: divide by the largest firing so that tiny
    # (even subnormal) firing cannot overflow 1/sum(f).
    fmax = 0.0
    for r in range(M):
        fmax = max(fmax, f_hi[r])
    if not fmax > 0.0:
        fmax = 1.0
    for r in range(M):
        w[fl + r] = f_lo[r] / fmax
        w[fh + r] = f_hi[r] / fmax
    _order_for(theta, method, w, ts, iw, 0, sfx, M)
    return _reduce(M, w, fl, fh, ts, ls, us, sfx, iw, 0, method, phi_out, 0)


@njit(cache=True, error_model="numpy", fastmath=False)
def wu_mendel_bounds(theta, f_lo, f_hi):
    """Wu–Mendel (2002) uncertainty bounds of the type-reduced interval.

    Returns
    -------
    (y_l_lower, y_l_upper, y_r_lower, y_r_upper) : tuple of float
        ``y_l_lower <= y_l <= y_l_upper`` and ``y_r_lower <= y_r <= y_r_upper``.
    """
    M = theta.shape[0]
    w = np.empty(3 * M)
    fmax = 0.0
    for k in range(M):
        fmax = max(fmax, f_hi[k])
    if not fmax > 0.0:
        fmax = 1.0
    for k in range(M):
        w[k] = theta[k]
        w[M + k] = f_lo[k] / fmax
        w[2 * M + k] = f_hi[k] / fmax
    _fix_degenerate(M, w, M, 2 * M)
    _wu_mendel_floor(M, w, M, 2 * M)
    return _wu_mendel_bounds_at(M, w, 0, M, 2 * M)


@_helper
def _it2_into(x, kinds, mf, rules, theta, method, phi_out, w, iw):
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    M = rules.shape[0]
    fl, fh, ts, ls, us, sfx, size = _layout(p, nmax, M)
    _order_for(theta, method, w, ts, iw, 0, sfx, M)
    _firing_scaled_into(x, 0, kinds, mf, rules, w, fl, fh, iw, 2 * M)
    return _reduce(M, w, fl, fh, ts, ls, us, sfx, iw, 0, method, phi_out, 0)


@njit(cache=True, _nrt=False, error_model="numpy", fastmath=False)
def it2_full(x, kinds, mf, rules, theta, method, phi_out):
    """Full result for one input vector.

    Parameters
    ----------
    x : float64 (p,)
    kinds, mf, rules : packed system (see module docstring)
    theta : float64 (M,)
    method : int, one of ``METHOD_*``
    phi_out : float64 (M,), written with phi of equation (17)

    Returns
    -------
    (y, y_l, y_r, k_l, k_r) : (float, float, float, int, int)
    """
    p = kinds.shape[0]
    M = rules.shape[0]
    size = _layout(p, kinds.shape[1], M)[6]
    ni = 2 * M + 2 * p
    if size + ni <= _STACK_MAX_WORDS:
        w = _stack_f64(size)
        iw = _stack_i64(ni)
        return _it2_into(x, kinds, mf, rules, theta, method, phi_out, w, iw)
    raise ValueError("system too large for the single-input kernel's stack scratch "
                     "(about 2900 rules); use it2_full_batch with one row")


@njit(cache=True, _nrt=False, error_model="numpy", fastmath=False)
def it2_output(x, kinds, mf, rules, theta, method, phi_out):
    """Returns y (float) and writes the regressor phi (eq. 17) into phi_out.

    No heap allocation and no reference counting for systems with up to about 2900 rules (the
    scratch lives on the stack); larger systems raise ValueError (use the batch kernel).

    Parameters
    ----------
    x : float64 (p,)
        One input vector.
    kinds : int64 (p, nmax)
        Kind of set j of input i (``KIND_UNCERTAIN_STD``, ``KIND_UNCERTAIN_MEAN``, ``KIND_NONE``).
    mf : float64 (p, nmax, 4)
        Kind 0: ``[c, c, s_lo, s_hi]``; kind 1: ``[c1, c2, s, s]``.
    rules : int64 (M, p)
        The set index used by each input in each rule.
    theta : float64 (M,)
        Consequent centroids (the adaptive parameters).
    method : int
        One of ``METHOD_*``.
    phi_out : float64 (M,)
        Output buffer for phi = (xi_l + xi_r)/2.

    Returns
    -------
    y : float
        ``theta^T phi`` = (y_l + y_r)/2, equation (17).
    """
    p = kinds.shape[0]
    M = rules.shape[0]
    size = _layout(p, kinds.shape[1], M)[6]
    ni = 2 * M + 2 * p
    if size + ni <= _STACK_MAX_WORDS:
        w = _stack_f64(size)
        iw = _stack_i64(ni)
        return _it2_into(x, kinds, mf, rules, theta, method, phi_out, w, iw)[0]
    raise ValueError("system too large for the single-input kernel's stack scratch "
                     "(about 2900 rules); use it2_output_batch with one row")


@njit(cache=True, error_model="numpy", fastmath=False)
def _batch(X, kinds, mf, rules, theta, method, y_out, yl_out, yr_out, kl_out, kr_out, phi_out,
           full):
    B = X.shape[0]
    p = kinds.shape[0]
    nmax = kinds.shape[1]
    M = rules.shape[0]
    fl, fh, ts, ls, us, sfx, size = _layout(p, nmax, M)
    w = np.empty(size)
    iw = np.empty(2 * M + 2 * p, np.int64)
    # Flat views made once per batch (a row view per input would cost its reference counting).
    xv = np.ascontiguousarray(X).reshape(B * p)
    phi = phi_out.reshape(B * M)
    # theta is the same for every row: sort it once.
    _order_for(theta, method, w, ts, iw, 0, sfx, M)
    for b in range(B):
        _firing_scaled_into(xv, b * p, kinds, mf, rules, w, fl, fh, iw, 2 * M)
        y, yl, yr, kl, kr = _reduce(M, w, fl, fh, ts, ls, us, sfx, iw, 0, method, phi, b * M)
        y_out[b] = y
        if full:
            yl_out[b] = yl
            yr_out[b] = yr
            kl_out[b] = kl
            kr_out[b] = kr


@njit(cache=True, error_model="numpy", fastmath=False)
def it2_output_batch(X, kinds, mf, rules, theta, method, y_out, phi_out):
    """Batch of inputs: y and phi for every row of ``X``; ``theta`` is sorted once.

    Parameters
    ----------
    X : float64 (B, p)
    kinds, mf, rules, theta, method : as :func:`it2_output`
    y_out : float64 (B,), written
    phi_out : float64 (B, M) C-contiguous, written (row b is phi of equation (17) at ``X[b]``)
    """
    dummy_f = np.empty(0)
    dummy_i = np.empty(0, np.int64)
    _batch(X, kinds, mf, rules, theta, method, y_out, dummy_f, dummy_f, dummy_i, dummy_i,
           phi_out, False)


@njit(cache=True, error_model="numpy", fastmath=False)
def it2_full_batch(X, kinds, mf, rules, theta, method, y_out, yl_out, yr_out, kl_out, kr_out,
                   phi_out):
    """Batch of inputs with the full result: y, y_l, y_r, k_l, k_r (all (B,)) and phi (B, M)."""
    _batch(X, kinds, mf, rules, theta, method, y_out, yl_out, yr_out, kl_out, kr_out, phi_out,
           True)
