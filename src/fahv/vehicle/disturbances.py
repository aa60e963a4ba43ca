"""Disturbance block: a vertical gust entering the plant as an angle-of-attack disturbance.

Two gust shapes (``kind``): a discrete 1-cosine gust
``w_g = (A/2)(1 - cos(2 pi (t - t0)/T))`` for ``t0 <= t <= t0 + T``, and Dryden-like random turbulence,
the first-order shaping filter ``w_g' = -(V/L) w_g + sigma sqrt(2 V/L) xi`` driven by unit white noise
``xi`` (held over each integration step, ``xi = N(0, 1)/sqrt(dt)``), whose stationary standard
deviation is ``sigma``. The angle of attack seen by the aerodynamics is ``alpha + w_g/V``
(:func:`fahv.vehicle.eom.plant_rhs_gust`). The atmosphere error (a density scale) is a change of the
truth model's rho0, not a block.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["GUST_KINDS", "GUST_PARAMETER_NAMES", "gust_velocity", "gust_derivatives"]

GUST_KINDS = ("none", "one-minus-cosine", "dryden")
G_NONE, G_ONE_MINUS_COSINE, G_DRYDEN = 0, 1, 2
GUST_PARAMETER_NAMES = ("kind", "amplitude", "t_start", "duration", "sigma", "scale_length")
GP_KIND, GP_AMPLITUDE, GP_T_START, GP_DURATION, GP_SIGMA, GP_SCALE_LENGTH = range(6)
N_GUST_PARAMETERS = 6
N_GUST_STATES = 1


@njit(cache=True)
def gust_velocity(t, xg, pg):
    """Vertical gust velocity w_g (ft/s, positive up) at time ``t``."""
    kind = int(pg[GP_KIND])
    if kind == G_ONE_MINUS_COSINE:
        t0 = pg[GP_T_START]
        T = pg[GP_DURATION]
        if t0 <= t <= t0 + T:
            return 0.5 * pg[GP_AMPLITUDE] * (1.0 - math.cos(2.0 * math.pi * (t - t0) / T))
        return 0.0
    if kind == G_DRYDEN:
        return xg[0]
    return 0.0


@njit(cache=True)
def gust_derivatives(V, xg, pg, xi, dxg):
    """Derivative of the Dryden-like shaping filter (zero for the other kinds); ``xi`` white noise."""
    if int(pg[GP_KIND]) == G_DRYDEN:
        a = V / pg[GP_SCALE_LENGTH]
        dxg[0] = -a * xg[0] + pg[GP_SIGMA] * math.sqrt(2.0 * a) * xi
    else:
        dxg[0] = 0.0
