"""Counter-based Gaussian noise: a pure function of (seed, run, channel, sample).

Every random number of a run (sensor noise, turbulence) is computed from its key instead of being
drawn from a stateful generator, so a run is bit-identical whatever the batch size, the order in
which runs are computed, resumption or the number of workers. The key is hashed with the
SplitMix64 finaliser (Steele, Lea and Flood, "Fast splittable pseudorandom number generators",
OOPSLA 2014), applied once per key word; two 53-bit uniforms give one normal by Box-Muller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["counter_normal", "counter_uniform", "normal_samples"]

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO_M53 = 1.0 / 9007199254740992.0


@njit(cache=True, inline="always")
def _mix(z):
    """SplitMix64 finaliser: a bijective avalanche of a 64-bit word."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True)
def counter_uniform(seed, run, channel, sample, j):
    """Uniform number in (0, 1) for the key (seed, run, channel, sample, j); all non-negative ints."""
    z = _mix(np.uint64(seed) + _GOLDEN)
    z = _mix(z ^ (np.uint64(run) + _GOLDEN))
    z = _mix(z ^ (np.uint64(channel) + _GOLDEN))
    z = _mix(z ^ (np.uint64(sample) + _GOLDEN))
    z = _mix(z ^ (np.uint64(j) + _GOLDEN))
    return (float(z >> _S11) + 0.5) * _TWO_M53


@njit(cache=True)
def counter_normal(seed, run, channel, sample):
    """Standard normal number for the key (seed, run, channel, sample), by Box-Muller."""
    u1 = counter_uniform(seed, run, channel, sample, 0)
    u2 = counter_uniform(seed, run, channel, sample, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def normal_samples(seed, run, channel, first, n):
    """``n`` consecutive standard normals of one channel, samples ``first .. first + n - 1``.

    Parameters
    ----------
    seed, run, channel : int
        Key words (non-negative).
    first : int
        First sample index.
    n : int
        Number of samples.

    Returns
    -------
    ndarray (n,)
    """
    out = np.empty(n)
    for k in range(n):
        out[k] = counter_normal(seed, run, channel, first + k)
    return out
