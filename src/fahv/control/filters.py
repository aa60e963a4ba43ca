"""Second-order linear filters: reference prefilters, command filters and the hdot differentiator.

All three are omega_n^2 / (s^2 + 2 zeta omega_n s + omega_n^2) acting on an input u, with the filter
output x and its derivative xdot as states (docs/controller.md, "Filters and initial states"): the
derivative of a virtual control is taken from its filter, never differentiated analytically.
"""

from __future__ import annotations

from numba import njit

__all__ = ["second_order_filter"]


@njit(cache=True)
def second_order_filter(x, xdot, u, omega_n, zeta):
    """(x', xdot') of x'' = omega_n^2 (u - x) - 2 zeta omega_n x'."""
    return xdot, omega_n * omega_n * (u - x) - 2.0 * zeta * omega_n * xdot
