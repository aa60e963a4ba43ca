"""A user's own controller plugged into the closed loop: LQR with integral action from V, h, q.

The controller is a ``ControllerBlock`` (``fahv.control.base``): a compiled kernel with the
contract ``step(t, xc, y, r, pc, data, work, u, dxc, diag)`` and a ``build`` that returns its
arrays. It sees only the measurements V, h, q and the references; it estimates the flight-path
angle from a differentiated altitude (gamma_hat = hdot_f / V) and the pitch attitude by
integrating q (alpha_hat = theta_hat - gamma_hat), and feeds back the rigid-body state with a gain
designed by python-control's ``lqr`` on the trim linearisation at the initial flight condition,
with integrators of the V and h errors. The bending modes are left out of the design.

Run: ``python examples/custom_linear_controller.py`` (flies the paper scenario, nominal model,
and prints the requirement results).
"""

from __future__ import annotations

import control
import numpy as np
from numba import njit

from fahv.control.base import ControllerArrays, ControllerBlock
from fahv.control.filters import second_order_filter
from fahv.sim import simulate
from fahv.sim.requirements import check_requirements
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.linearise import trim_and_linearise

# controller state: differentiator on h, integrated q, integrals of the V and h errors
X_HF, X_HDOT_F, X_THETA, X_INT_V, X_INT_H = range(5)
# parameters: trim inputs and attitude, differentiator
P_PHI0, P_DE0, P_THETA0, P_ALPHA0, P_W, P_Z = range(6)


@njit(cache=True)
def lqr_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """u = u0 - K [V - V_d, h - h_d, gamma_hat - gamma_d, alpha_hat - alpha0, q, int e_V, int e_h]."""
    K = data[0]
    V, h, q = y[0], y[1], y[2]
    V_d, h_d, hdot_d = r[0], r[3], r[4]
    gamma_hat = xc[X_HDOT_F] / V
    alpha_hat = pc[P_THETA0] + xc[X_THETA] - gamma_hat
    dx = work[0:7]
    dx[0] = V - V_d
    dx[1] = h - h_d
    dx[2] = gamma_hat - hdot_d / V_d
    dx[3] = alpha_hat - pc[P_ALPHA0]
    dx[4] = q
    dx[5] = xc[X_INT_V]
    dx[6] = xc[X_INT_H]
    u[0] = pc[P_PHI0]
    u[1] = pc[P_DE0]
    for j in range(7):
        u[0] -= K[0, j] * dx[j]
        u[1] -= K[1, j] * dx[j]
    dxc[X_HF], dxc[X_HDOT_F] = second_order_filter(xc[X_HF], xc[X_HDOT_F], h, pc[P_W], pc[P_Z])
    dxc[X_THETA] = q
    dxc[X_INT_V] = V - V_d
    dxc[X_INT_H] = h - h_d
    if diag.shape[0] > 0:
        diag[0] = alpha_hat
        diag[1] = gamma_hat


class LinearLQRController(ControllerBlock):
    """LQR with integral action on the rigid-body trim linearisation (a user's own block)."""

    name = "user-lqr"
    kernel = lqr_step
    state_names = ("h_f", "hdot_f", "theta_int", "int_e_V", "int_e_h")
    diag_names = ("alpha_hat_lqr", "gamma_hat_lqr")
    estimates = {}

    def __init__(self, q_weights=(1.0, 1.0, 1e4, 1e4, 1e3, 1e-2, 1e-2), r_weights=(1e2, 1e3)):
        self.q_weights = tuple(q_weights)
        self.r_weights = tuple(r_weights)

    def build(self, vehicle, scenario, envelope, y0, r0, u0):
        """Design the gain at the initial trim and start every state at its equilibrium."""
        tr, A, B = trim_and_linearise(vehicle, y0[0], y0[1])
        rigid = slice(0, 5)                          # V, h, gamma, alpha, q
        Ar, Br = A[rigid, rigid], B[rigid, :]
        Aa = np.zeros((7, 7))
        Aa[:5, :5] = Ar
        Aa[5, 0] = 1.0                               # d/dt int e_V = e_V
        Aa[6, 1] = 1.0                               # d/dt int e_h = e_h
        Ba = np.vstack([Br, np.zeros((2, 2))])
        K, _, _ = control.lqr(Aa, Ba, np.diag(self.q_weights), np.diag(self.r_weights))
        pc = np.array([tr.phi, tr.delta_e, tr.alpha, tr.alpha, 100.0, 0.9])
        x0 = np.array([y0[1], 0.0, 0.0, 0.0, 0.0])
        return ControllerArrays(params=pc, data=(np.ascontiguousarray(K),), x0=x0, n_work=7)

    def eigenvalues(self):
        """Poles of the altitude differentiator."""
        return np.roots([1.0, 2 * 0.9 * 100.0, 100.0 ** 2]).tolist()

    def describe(self):
        """The design weights."""
        return {"name": self.name, "class": type(self).__name__,
                "q_weights": list(self.q_weights), "r_weights": list(self.r_weights)}


def main() -> None:
    r = simulate(controller=LinearLQRController(), scenario=paper_scenario())
    print(f"user-lqr / nominal: {r.status}; max |e_h| after 10 s = "
          f"{r.metrics['max_abs_e_h_settled']:.3g} ft, max |e_V| after 10 s = "
          f"{r.metrics['max_abs_e_V_settled']:.3g} ft/s")
    for c in check_requirements(r.metrics, "nominal"):
        print(f"  {c['name']:36s} {c['value']:10.4g} {c['unit']:6s} "
              f"{'met' if c['ok'] else 'NOT met'}")


if __name__ == "__main__":
    main()
