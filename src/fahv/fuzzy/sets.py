"""Interval type-2 fuzzy sets: Gaussian (uncertain standard deviation or mean) and trapezoidal.

Frozen dataclasses that evaluate their lower and upper membership functions on scalars or arrays:

* :class:`GaussianUncertainStd` — centre ``c``, standard deviation in ``[sigma_lo, sigma_hi]``:
  upper MF ``exp(-(x - c)^2 / (2 sigma_hi^2))``, lower MF the same with ``sigma_lo``.
* :class:`GaussianUncertainMean` — mean in ``[mean_lo, mean_hi]``, standard deviation ``sigma``:
  upper MF 1 between the means and the one-sided Gaussians outside, lower MF the smaller of the
  two Gaussians.
* :class:`TrapezoidalIT2` (and :func:`triangular_it2`, a trapezoid with one peak) — MATLAB's
  ``fismftype2`` convention for ``trapmf``/``trimf``: the upper MF is the trapezoid with feet
  ``a, d`` and shoulders ``b, c``; the lower MF is ``lower_scale`` times the same shape whose feet
  are moved in to where the upper MF equals ``lower_lag`` (left and right lags may differ), so
  the lower MF becomes positive where the upper MF exceeds the lag and peaks at ``lower_scale``.

The area between the two MFs is the footprint of uncertainty (FOU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Union

import numpy as np

from fahv.fuzzy.kernels import KIND_TRAPEZOID, KIND_UNCERTAIN_MEAN, KIND_UNCERTAIN_STD

__all__ = ["GaussianUncertainStd", "GaussianUncertainMean", "TrapezoidalIT2", "triangular_it2",
           "IT2Set"]


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return v


def _gauss(x, c, s):
    d = (np.asarray(x, dtype=float) - c) / s
    return np.exp(-0.5 * d * d)


def _out(x, value):
    # Scalars in, scalars out.
    return float(value) if np.ndim(x) == 0 else value


@dataclass(frozen=True)
class GaussianUncertainStd:
    """Gaussian IT2 set with uncertain standard deviation.

    Parameters
    ----------
    center : float
        Centre ``c`` of both MFs.
    sigma_lo, sigma_hi : float
        Standard deviations of the lower and upper MF, ``0 < sigma_lo <= sigma_hi``.
    name : str
        Linguistic label, used by rules and plots.
    """

    center: float
    sigma_lo: float
    sigma_hi: float
    name: str = ""

    kind: ClassVar[int] = KIND_UNCERTAIN_STD

    def __post_init__(self) -> None:
        c = _finite("center", self.center)
        lo = _finite("sigma_lo", self.sigma_lo)
        hi = _finite("sigma_hi", self.sigma_hi)
        if lo <= 0.0:
            raise ValueError(f"sigma_lo must be > 0, got {lo!r}")
        if lo > hi:
            raise ValueError(f"sigma_lo must be <= sigma_hi (the lower MF lies inside the upper "
                             f"one), got sigma_lo={lo!r} > sigma_hi={hi!r}")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "sigma_lo", lo)
        object.__setattr__(self, "sigma_hi", hi)
        object.__setattr__(self, "name", str(self.name))

    @property
    def params(self) -> tuple[float, float, float, float]:
        """The packed row ``[c, c, s_lo, s_hi]`` of the kernels' ``mf`` array."""
        return (self.center, self.center, self.sigma_lo, self.sigma_hi)

    def upper(self, x):
        """Upper membership function at ``x`` (scalar or array)."""
        return _out(x, _gauss(x, self.center, self.sigma_hi))

    def lower(self, x):
        """Lower membership function at ``x`` (scalar or array)."""
        return _out(x, _gauss(x, self.center, self.sigma_lo))

    def __call__(self, x):
        """``(lower, upper)`` membership grades at ``x``."""
        return self.lower(x), self.upper(x)

    def span(self, width: float = 3.0) -> tuple[float, float]:
        """An interval holding the visible part of the set: centre +- ``width`` sigma_hi."""
        return (self.center - width * self.sigma_hi, self.center + width * self.sigma_hi)


@dataclass(frozen=True)
class GaussianUncertainMean:
    """Gaussian IT2 set with uncertain mean.

    Parameters
    ----------
    mean_lo, mean_hi : float
        The interval of means, ``mean_lo <= mean_hi``.
    sigma : float
        Standard deviation, > 0.
    name : str
        Linguistic label, used by rules and plots.
    """

    mean_lo: float
    mean_hi: float
    sigma: float
    name: str = ""

    kind: ClassVar[int] = KIND_UNCERTAIN_MEAN

    def __post_init__(self) -> None:
        m1 = _finite("mean_lo", self.mean_lo)
        m2 = _finite("mean_hi", self.mean_hi)
        s = _finite("sigma", self.sigma)
        if m1 > m2:
            raise ValueError(f"mean_lo must be <= mean_hi, got mean_lo={m1!r} > mean_hi={m2!r}")
        if s <= 0.0:
            raise ValueError(f"sigma must be > 0, got {s!r}")
        object.__setattr__(self, "mean_lo", m1)
        object.__setattr__(self, "mean_hi", m2)
        object.__setattr__(self, "sigma", s)
        object.__setattr__(self, "name", str(self.name))

    @property
    def center(self) -> float:
        """Midpoint of the interval of means."""
        return 0.5 * (self.mean_lo + self.mean_hi)

    @property
    def params(self) -> tuple[float, float, float, float]:
        """The packed row ``[c1, c2, s, s]`` of the kernels' ``mf`` array."""
        return (self.mean_lo, self.mean_hi, self.sigma, self.sigma)

    def upper(self, x):
        """Upper membership function at ``x``: 1 between the means, Gaussian tails outside."""
        xa = np.asarray(x, dtype=float)
        u = np.where(xa < self.mean_lo, _gauss(xa, self.mean_lo, self.sigma),
                     np.where(xa > self.mean_hi, _gauss(xa, self.mean_hi, self.sigma), 1.0))
        return _out(x, u)

    def lower(self, x):
        """Lower membership function at ``x``: the smaller of the two Gaussians."""
        xa = np.asarray(x, dtype=float)
        low = np.minimum(_gauss(xa, self.mean_lo, self.sigma), _gauss(xa, self.mean_hi, self.sigma))
        return _out(x, low)

    def __call__(self, x):
        """``(lower, upper)`` membership grades at ``x``."""
        return self.lower(x), self.upper(x)

    def span(self, width: float = 3.0) -> tuple[float, float]:
        """An interval holding the visible part of the set."""
        return (self.mean_lo - width * self.sigma, self.mean_hi + width * self.sigma)


def _trap(x, a, b, c, d):
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        left = np.where(x <= a, 0.0, (x - a) / (b - a)) if b > a else (x >= a).astype(float)
        right = np.where(x >= d, 0.0, (d - x) / (d - c)) if d > c else (x <= d).astype(float)
    return np.clip(np.minimum(left, right), 0.0, 1.0)


@dataclass(frozen=True)
class TrapezoidalIT2:
    """Trapezoidal IT2 set in MATLAB's ``fismftype2`` convention (``trapmf``; ``trimf`` if b == c).

    Parameters
    ----------
    a, b, c, d : float
        Upper MF: feet ``a``, ``d`` and shoulders ``b``, ``c``, ``a <= b <= c <= d``, ``a < d``.
    lower_scale : float
        Height of the lower MF, in (0, 1] (MATLAB's ``LowerScale``).
    lower_lag : float or (float, float)
        Upper-MF value at which the lower MF starts to rise, in [0, 1): one value for both sides
        or ``(left, right)`` (MATLAB's ``LowerLag``). The lower MF's feet are
        ``a + lag_left (b - a)`` and ``d - lag_right (d - c)``; its shoulders are ``b``, ``c``.
    name : str
        Linguistic label, used by rules and plots.
    """

    a: float
    b: float
    c: float
    d: float
    lower_scale: float = 1.0
    lower_lag: float | tuple[float, float] = 0.2
    name: str = ""

    kind: ClassVar[int] = KIND_TRAPEZOID

    def __post_init__(self) -> None:
        a, b, c, d = (_finite(n, v) for n, v in zip("abcd", (self.a, self.b, self.c, self.d)))
        if not (a <= b <= c <= d) or not a < d:
            raise ValueError(f"trapezoid corners must satisfy a <= b <= c <= d and a < d, got "
                             f"a={a!r}, b={b!r}, c={c!r}, d={d!r}")
        h = _finite("lower_scale", self.lower_scale)
        if not 0.0 < h <= 1.0:
            raise ValueError(f"lower_scale must be in (0, 1], got {h!r}")
        lag = self.lower_lag
        lags = tuple(lag) if isinstance(lag, (tuple, list, np.ndarray)) else (lag, lag)
        if len(lags) != 2:
            raise ValueError(f"lower_lag must be one value or (left, right), got {lag!r}")
        lags = tuple(_finite("lower_lag", v) for v in lags)
        for v in lags:
            if not 0.0 <= v < 1.0:
                raise ValueError(f"lower_lag values must be in [0, 1), got {lag!r}")
        for n, v in zip("abcd", (a, b, c, d)):
            object.__setattr__(self, n, v)
        object.__setattr__(self, "lower_scale", h)
        object.__setattr__(self, "lower_lag", lags)
        object.__setattr__(self, "name", str(self.name))

    @property
    def lower_feet(self) -> tuple[float, float]:
        """Feet of the lower MF: where the upper MF equals the left and right lag."""
        lag_l, lag_r = self.lower_lag
        return self.a + lag_l * (self.b - self.a), self.d - lag_r * (self.d - self.c)

    @property
    def center(self) -> float:
        """Midpoint of the shoulders."""
        return 0.5 * (self.b + self.c)

    @property
    def params(self) -> tuple[float, ...]:
        """The packed row ``[a, b, c, d, a_lo, d_lo, h]`` of the kernels' ``mf`` array."""
        a_lo, d_lo = self.lower_feet
        return (self.a, self.b, self.c, self.d, a_lo, d_lo, self.lower_scale)

    def upper(self, x):
        """Upper membership function at ``x`` (scalar or array)."""
        return _out(x, _trap(x, self.a, self.b, self.c, self.d))

    def lower(self, x):
        """Lower membership function at ``x`` (scalar or array)."""
        a_lo, d_lo = self.lower_feet
        return _out(x, self.lower_scale * _trap(x, a_lo, self.b, self.c, d_lo))

    def __call__(self, x):
        """``(lower, upper)`` membership grades at ``x``."""
        return self.lower(x), self.upper(x)

    def span(self, width: float = 0.1) -> tuple[float, float]:
        """An interval holding the support, widened by ``width`` of its length on each side."""
        m = width * (self.d - self.a)
        return (self.a - m, self.d + m)


def triangular_it2(a: float, b: float, c: float, lower_scale: float = 1.0,
                   lower_lag: float | tuple[float, float] = 0.2, name: str = "") -> TrapezoidalIT2:
    """Triangular IT2 set (MATLAB ``trimf`` with ``LowerScale``/``LowerLag``): feet a, c, peak b.

    Parameters
    ----------
    a, b, c : float
        Feet ``a``, ``c`` and peak ``b`` of the upper MF, ``a <= b <= c``, ``a < c``.
    lower_scale : float
        Height of the lower MF, in (0, 1].
    lower_lag : float or (float, float)
        Upper-MF value at which the lower MF starts to rise, in [0, 1).
    name : str
        Linguistic label.

    Returns
    -------
    TrapezoidalIT2
        The trapezoid with both shoulders at ``b``.
    """
    return TrapezoidalIT2(a, b, b, c, lower_scale, lower_lag, name)


IT2Set = Union[GaussianUncertainStd, GaussianUncertainMean, TrapezoidalIT2]
