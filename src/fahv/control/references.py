"""Reference block: step commands of V and h through second-order prefilters.

``x_d'' = omega_n^2 (x_cmd - x_d) - 2 zeta omega_n x_d'`` for x in {V, h}; the filter states give the
references V_d, Vdot_d, h_d, hdot_d of (35) and (42) exactly, and their second derivatives. The
commands step from their initial values by ``V_step`` and ``h_step`` at ``t_step``.
"""

from __future__ import annotations

from numba import njit

from fahv.control.filters import second_order_filter

__all__ = ["REFERENCE_STATE_NAMES", "REFERENCE_NAMES", "REFERENCE_PARAMETER_NAMES",
           "reference_outputs", "reference_derivatives"]

REFERENCE_STATE_NAMES = ("V_d", "Vdot_d", "h_d", "hdot_d")
X_VD, X_VDOT_D, X_HD, X_HDOT_D = 0, 1, 2, 3
N_REFERENCE_STATES = 4

#: What the flight computer receives as references (ft/s, ft/s^2, ft/s^3, ft, ft/s, ft/s^2).
REFERENCE_NAMES = ("V_d", "Vdot_d", "Vddot_d", "h_d", "hdot_d", "hddot_d")
R_VD, R_VDOT_D, R_VDDOT_D, R_HD, R_HDOT_D, R_HDDOT_D = range(6)
N_REFERENCES = 6

REFERENCE_PARAMETER_NAMES = ("V_cmd0", "V_step", "h_cmd0", "h_step", "t_step",
                             "V_omega", "V_zeta", "h_omega", "h_zeta")
RP_V_CMD0, RP_V_STEP, RP_H_CMD0, RP_H_STEP, RP_T_STEP, RP_V_OMEGA, RP_V_ZETA, RP_H_OMEGA, \
    RP_H_ZETA = range(9)
N_REFERENCE_PARAMETERS = 9


@njit(cache=True)
def _commands(t, pr):
    step = t >= pr[RP_T_STEP]
    V_cmd = pr[RP_V_CMD0] + (pr[RP_V_STEP] if step else 0.0)
    h_cmd = pr[RP_H_CMD0] + (pr[RP_H_STEP] if step else 0.0)
    return V_cmd, h_cmd


@njit(cache=True)
def reference_derivatives(t, xr, pr, dxr):
    """Prefilter state derivatives (the filters of the V and h step commands)."""
    V_cmd, h_cmd = _commands(t, pr)
    dxr[X_VD], dxr[X_VDOT_D] = second_order_filter(xr[X_VD], xr[X_VDOT_D], V_cmd,
                                                   pr[RP_V_OMEGA], pr[RP_V_ZETA])
    dxr[X_HD], dxr[X_HDOT_D] = second_order_filter(xr[X_HD], xr[X_HDOT_D], h_cmd,
                                                   pr[RP_H_OMEGA], pr[RP_H_ZETA])


@njit(cache=True)
def reference_outputs(t, xr, pr, r):
    """References for the flight computer (:data:`REFERENCE_NAMES`) from the prefilter states."""
    V_cmd, h_cmd = _commands(t, pr)
    r[R_VD] = xr[X_VD]
    r[R_VDOT_D] = xr[X_VDOT_D]
    _, r[R_VDDOT_D] = second_order_filter(xr[X_VD], xr[X_VDOT_D], V_cmd, pr[RP_V_OMEGA],
                                          pr[RP_V_ZETA])
    r[R_HD] = xr[X_HD]
    r[R_HDOT_D] = xr[X_HDOT_D]
    _, r[R_HDDOT_D] = second_order_filter(xr[X_HD], xr[X_HDOT_D], h_cmd, pr[RP_H_OMEGA],
                                          pr[RP_H_ZETA])
