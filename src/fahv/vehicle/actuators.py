"""Actuator block: elevator (the canard follows through k_ec) and fuel-flow dynamics with limits.

Elevator: ideal (the limited command acts at once) or second order,
``delta_e'' = omega^2 (sat(u) - delta_e) - 2 zeta omega delta_e'``, with the rate held inside
``[-rate_max, rate_max]`` and the position stopped at its limits. Fuel equivalence ratio: ideal or
first order, ``tau phi' = sat(u) - phi``. ``sat`` clips a command to its position limits. The states
``[delta_e, delta_e_rate, phi]`` start at the trim inputs.
"""

from __future__ import annotations

from numba import njit

__all__ = ["ACTUATOR_STATE_NAMES", "N_ACTUATOR_STATES", "ACTUATOR_PARAMETER_NAMES",
           "actuator_positions", "actuator_derivatives", "clip"]

ACTUATOR_STATE_NAMES = ("delta_e_act", "delta_e_rate_act", "phi_act")
A_DE, A_DE_RATE, A_PHI = 0, 1, 2
N_ACTUATOR_STATES = 3

ACTUATOR_PARAMETER_NAMES = ("de_dynamic", "de_omega", "de_zeta", "de_rate_max", "de_min",
                            "de_max", "phi_dynamic", "phi_tau", "phi_min", "phi_max")
(AP_DE_DYNAMIC, AP_DE_OMEGA, AP_DE_ZETA, AP_DE_RATE_MAX, AP_DE_MIN, AP_DE_MAX,
 AP_PHI_DYNAMIC, AP_PHI_TAU, AP_PHI_MIN, AP_PHI_MAX) = range(10)
N_ACTUATOR_PARAMETERS = 10


@njit(cache=True, inline="always")
def clip(x, lo, hi):
    """x limited to [lo, hi]."""
    return lo if x < lo else (hi if x > hi else x)


@njit(cache=True)
def actuator_positions(xa, phi_cmd, delta_e_cmd, pa):
    """Applied (phi, delta_e): the actuator states, or the limited commands for ideal actuators."""
    if pa[AP_PHI_DYNAMIC] > 0.5:
        phi = clip(xa[A_PHI], pa[AP_PHI_MIN], pa[AP_PHI_MAX])
    else:
        phi = clip(phi_cmd, pa[AP_PHI_MIN], pa[AP_PHI_MAX])
    if pa[AP_DE_DYNAMIC] > 0.5:
        delta_e = clip(xa[A_DE], pa[AP_DE_MIN], pa[AP_DE_MAX])
    else:
        delta_e = clip(delta_e_cmd, pa[AP_DE_MIN], pa[AP_DE_MAX])
    return phi, delta_e


@njit(cache=True)
def actuator_derivatives(xa, phi_cmd, delta_e_cmd, pa, dxa):
    """State derivative of the actuators (zero for the ideal ones)."""
    dxa[A_DE] = 0.0
    dxa[A_DE_RATE] = 0.0
    dxa[A_PHI] = 0.0
    if pa[AP_PHI_DYNAMIC] > 0.5:
        u = clip(phi_cmd, pa[AP_PHI_MIN], pa[AP_PHI_MAX])
        dxa[A_PHI] = (u - xa[A_PHI]) / pa[AP_PHI_TAU]
    if pa[AP_DE_DYNAMIC] > 0.5:
        w = pa[AP_DE_OMEGA]
        rate_max = pa[AP_DE_RATE_MAX]
        u = clip(delta_e_cmd, pa[AP_DE_MIN], pa[AP_DE_MAX])
        rate = xa[A_DE_RATE]
        accel = w * w * (u - xa[A_DE]) - 2.0 * pa[AP_DE_ZETA] * w * rate
        # rate limit: the rate state does not grow past its bound (no wind-up inside the servo)
        if (rate >= rate_max and accel > 0.0) or (rate <= -rate_max and accel < 0.0):
            accel = 0.0
        rate = clip(rate, -rate_max, rate_max)
        # position stops
        if (xa[A_DE] >= pa[AP_DE_MAX] and rate > 0.0) or (xa[A_DE] <= pa[AP_DE_MIN] and rate < 0.0):
            rate = 0.0
        dxa[A_DE] = rate
        dxa[A_DE_RATE] = accel
