"""Interval type-2 Gaussian fuzzy sets (SPEC section 3).

Two kinds, both frozen dataclasses that evaluate their lower and upper membership functions on
scalars or arrays:

* :class:`GaussianUncertainStd` — centre ``c``, standard deviation in ``[sigma_lo, sigma_hi]``:
  upper MF ``exp(-(x - c)^2 / (2 sigma_hi^2))``, lower MF the same with ``sigma_lo``.
* :class:`GaussianUncertainMean` — mean in ``[mean_lo, mean_hi]``, standard deviation ``sigma``:
  upper MF 1 between the means and the one-sided Gaussians outside, lower MF the smaller of the
  two Gaussians.

The area between the two MFs is the footprint of uncertainty (FOU).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Union

import numpy as np

from fahv.fuzzy.kernels import KIND_UNCERTAIN_MEAN, KIND_UNCERTAIN_STD

__all__ = ["GaussianUncertainStd", "GaussianUncertainMean", "IT2Set"]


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


IT2Set = Union[GaussianUncertainStd, GaussianUncertainMean]
