"""Exact rational reference for centre-of-sets type reduction (Python ``fractions``).

Every float input is converted to the rational number it is, and every candidate switch point is
evaluated without rounding, so the reference shares neither logic nor rounding with the kernels.
System firing is computed from exact rational log grades, exponentiated to 60 significant digits
with :mod:`decimal` (whose exponent range has no underflow), divided by the largest upper firing
and only then rounded to double: the firing a perfect double-precision implementation would
reduce.
"""

from __future__ import annotations

import decimal
from fractions import Fraction

_CTX = decimal.Context(prec=60, Emin=-10**9, Emax=10**9)


def fallback(f_lo, f_hi):
    """The documented degenerate-firing convention: zero lower -> upper; zero upper -> all 1."""
    if all(v == 0 for v in f_hi):
        return [Fraction(1)] * len(f_hi), [Fraction(1)] * len(f_hi)
    if all(v == 0 for v in f_lo):
        return list(f_hi), list(f_hi)
    return list(f_lo), list(f_hi)


class ExactReduction:
    """y_l, y_r, and the value and phi of every switch point, in exact arithmetic.

    Parameters
    ----------
    theta, f_lo, f_hi : sequences of float
        Consequents and firing interval (``0 <= f_lo <= f_hi``).
    """

    def __init__(self, theta, f_lo, f_hi):
        t = [Fraction(float(v)) for v in theta]
        lo = [Fraction(float(v)) for v in f_lo]
        hi = [Fraction(float(v)) for v in f_hi]
        lo, hi = fallback(lo, hi)
        self.M = M = len(t)
        self.order = sorted(range(M), key=lambda i: t[i])      # stable
        self.t = [t[i] for i in self.order]
        self.lo = [lo[i] for i in self.order]
        self.hi = [hi[i] for i in self.order]
        ts = self.t
        self.candidates = [k for k in range(M + 1) if k in (0, M) or ts[k - 1] < ts[k]]
        self.y_l = min(self.value(k, True) for k in self.candidates)
        self.y_r = max(self.value(k, False) for k in self.candidates)
        self.max_abs_theta = max(abs(v) for v in t)

    def weights(self, k, left):
        """Firing used at switch point k: upper below k for y_l, lower below k for y_r."""
        below, above = (self.hi, self.lo) if left else (self.lo, self.hi)
        return [below[i] if i < k else above[i] for i in range(self.M)]

    def value(self, k, left):
        w = self.weights(k, left)
        return sum(a * b for a, b in zip(w, self.t)) / sum(w)

    def phi(self, k_l, k_r):
        """phi = (xi_l + xi_r)/2 of equation (17) at the given switch points, in rule order."""
        wl = self.weights(k_l, True)
        wr = self.weights(k_r, False)
        dl = sum(wl)
        dr = sum(wr)
        out = [Fraction(0)] * self.M
        for k, r in enumerate(self.order):
            out[r] = (wl[k] / dl + wr[k] / dr) / 2
        return out


def _exp(q: Fraction) -> Fraction:
    """exp of a rational to 60 significant digits, as a rational (no underflow)."""
    d = _CTX.divide(decimal.Decimal(q.numerator), decimal.Decimal(q.denominator))
    return Fraction(_CTX.exp(d))


def _log_grades(kind, row, x):
    """Exact rational (log lower, log upper) of one set; None stands for log 0."""
    x = Fraction(float(x))
    r = [Fraction(float(v)) for v in row]
    if kind == 0:
        c, _, s_lo, s_hi = r[:4]
        return -(x - c) ** 2 / (2 * s_lo ** 2), -(x - c) ** 2 / (2 * s_hi ** 2)
    if kind == 1:
        c1, c2, s, _ = r[:4]
        du = x - c1 if x < c1 else (x - c2 if x > c2 else Fraction(0))
        dl = x - c2 if x <= (c1 + c2) / 2 else x - c1
        return -dl ** 2 / (2 * s ** 2), -du ** 2 / (2 * s ** 2)
    a, b, c, d, a_lo, d_lo, h = r[:7]

    def trap(a, b, c, d):
        if x < b:
            return Fraction(0) if x <= a else (x - a) / (b - a)
        if x > c:
            return Fraction(0) if x >= d else (d - x) / (d - c)
        return Fraction(1)

    up = trap(a, b, c, d)
    low = h * trap(a_lo, b, c, d_lo)
    # Linear grades: keep them as ("lin", value) so that no log is needed.
    return ("lin", low), ("lin", up)


def system_firing(x, kinds, mf, rules):
    """Firing of every rule divided by the largest upper firing, rounded to double at the end.

    Returns two lists of floats (the largest upper firing is 1; all 0 if nothing fires).
    """
    M, p = rules.shape
    logs_lo = []
    logs_hi = []
    lin_lo = []
    lin_hi = []
    for r in range(M):
        sl = Fraction(0)
        su = Fraction(0)
        pl = Fraction(1)
        pu = Fraction(1)
        for i in range(p):
            j = int(rules[r, i])
            a, b = _log_grades(int(kinds[i, j]), mf[i, j], x[i])
            if isinstance(a, tuple):
                pl *= a[1]
                pu *= b[1]
            else:
                sl += a
                su += b
        logs_lo.append(sl)
        logs_hi.append(su)
        lin_lo.append(pl)
        lin_hi.append(pu)
    # Firing = lin * exp(log); the largest upper one among rules with lin_hi > 0.
    live = [r for r in range(M) if lin_hi[r] > 0]
    if not live:
        return [0.0] * M, [0.0] * M
    ref = max(live, key=lambda r: (logs_hi[r] + _log_fraction(lin_hi[r])))
    out_lo = []
    out_hi = []
    for r in range(M):
        if lin_hi[r] == 0:
            out_hi.append(0.0)
        else:
            out_hi.append(float(lin_hi[r] / lin_hi[ref] * _exp(logs_hi[r] - logs_hi[ref])))
        if lin_lo[r] == 0:
            out_lo.append(0.0)
        else:
            out_lo.append(float(lin_lo[r] / lin_hi[ref] * _exp(logs_lo[r] - logs_hi[ref])))
    return out_lo, out_hi


def _log_fraction(q: Fraction) -> Fraction:
    """A rational close to log(q) (only used to pick the largest firing)."""
    d = _CTX.divide(decimal.Decimal(q.numerator), decimal.Decimal(q.denominator))
    return Fraction(_CTX.ln(d))
