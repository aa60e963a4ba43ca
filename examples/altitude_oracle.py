"""How small can the altitude transient of a manoeuvre's start be? (issue 13, docs/robust.md)

An open-loop *oracle*: it knows the truth model exactly and plans the whole elevator and fuel
history of the first ``--horizon`` seconds ahead, on the truth's equations of motion (1)-(6) with
the profile's actuators, through the loop's own actuator block (the ``realistic`` elevator servo
with its rate limit and position stops, the one-sample computation delay and the fuel lag; the
``ideal`` profile's instant actuators within their position limits). It minimises the peak
altitude error against the prefiltered reference, with the velocity error kept within 1.9 ft/s
and an end state that can go on tracking (climb-rate error within 1 ft/s, |q| within 0.5 deg/s,
elevator at most 17 deg).

No controller that has to learn the model, or measures through noise, can do better than what
the oracle finds; the oracle itself is a local optimiser (L-BFGS-B from a few starts), so its
figure is an upper bound of the least peak, not a proof that less is impossible.

The elevator history is parametrised through a stabilising feedback on the truth's alpha and q,
``delta_e = delta_e(0) + K_a (alpha - alpha_r(t)) + K_q (q - alphadot_r(t))`` with the reference
``alpha_r`` piecewise linear (knots every 0.05 s): a plain open-loop elevator history on the
unstable short period would make the optimisation ill-conditioned. Every elevator history is
reachable this way. The fuel ratio is piecewise linear (knots every 0.25 s).

Run: ``python examples/altitude_oracle.py --profile realistic`` (about 3 minutes);
``--scenario``, ``--case`` and ``--horizon`` choose the manoeuvre.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.optimize import minimize

from fahv.control.robust import RobustController
from fahv.control.robust_settings import load_robust
from fahv.sim.loop import Z_ACT, Z_PLANT
from fahv.sim.run import prepare, run_prepared
from fahv.sim.scenario import load_scenario
from fahv.vehicle.actuators import (A_DE, A_DE_RATE, A_PHI, AP_DE_DYNAMIC, AP_DE_MAX, AP_DE_MIN,
                                    N_ACTUATOR_STATES, actuator_derivatives, actuator_positions,
                                    clip)
from fahv.vehicle.eom import N_STATES, STATE_NAMES, plant_rhs

DT = 0.001                  # s: RK4 step of the oracle's integration
ALPHA_KNOT = 0.05           # s: spacing of the alpha_r knots
PHI_KNOT = 0.25             # s: spacing of the fuel-ratio knots
SAMPLE = 25                 # steps: the peak is taken every 25 ms
E_V_MAX = 1.9               # ft/s: velocity error kept below the 2 ft/s requirement
FEEDBACK_STARTS = ((10.0, 1.0), (6.0, 0.6), (15.0, 1.5))   # (K_a, K_q s): the starts
# end state that can go on tracking
HDOT_END = 1.0              # ft/s
Q_END_DEG = 0.5             # deg/s
DE_END_DEG = 17.0           # deg: 3 deg of the 20 deg limit left for the pitch loop

# columns of the trajectory array: the plant, the actuator block's states, the elevator command
N_PLANT = N_STATES
X_V, X_H, X_GAMMA, X_ALPHA, X_Q = (STATE_NAMES.index(n) for n in ("V", "h", "gamma", "alpha", "q"))
X_DE, X_DE_RATE, X_PHI = N_PLANT + A_DE, N_PLANT + A_DE_RATE, N_PLANT + A_PHI
X_CMD = N_PLANT + N_ACTUATOR_STATES
N_COLUMNS = X_CMD + 1


@njit(cache=True)
def _derivative(x, cmd, phi_cmd, p, pa, dx, dxa, out):
    """The truth's (1)-(6) driven through the loop's own actuator block."""
    phi, de = actuator_positions(x[N_PLANT:], phi_cmd, cmd, pa)
    plant_rhs(x[:N_PLANT], phi, de, p, dx)
    actuator_derivatives(x[N_PLANT:], phi_cmd, cmd, pa, dxa)
    out[:N_PLANT] = dx
    out[N_PLANT:] = dxa


@njit(cache=True)
def oracle_trajectory(alpha_r, alphadot_r, phi_cmd, x0, p, pa, dt, de_0, delay_steps, k_a, k_q):
    """RK4 of the truth's equations (1)-(6) with the feedback-parametrised elevator command.

    The actuators are the loop's block (:mod:`fahv.vehicle.actuators`) with the profile's
    parameters ``pa``. Returns an array (n + 1, 15): the 11 plant states, the actuator states
    (deflection, rate, fuel ratio) and the elevator command (rad). A state past 35 deg of alpha
    is frozen.
    """
    n = len(alpha_r) - 1
    out = np.empty((n + 1, N_COLUMNS))
    x = np.empty(N_PLANT + N_ACTUATOR_STATES)
    x[:N_PLANT] = x0
    x[X_DE] = de_0
    x[X_DE_RATE] = 0.0
    x[X_PHI] = phi_cmd[0]
    cmds = np.empty(n + 1)
    dx = np.empty(N_PLANT)
    dxa = np.empty(N_ACTUATOR_STATES)
    k = np.empty((4, len(x)))
    xs = np.empty(len(x))
    out[0, :X_CMD] = x
    out[0, X_CMD] = de_0
    for i in range(n):
        u = de_0 + k_a * (x[X_ALPHA] - alpha_r[i]) + k_q * (x[X_Q] - alphadot_r[i])
        cmds[i] = clip(u, pa[AP_DE_MIN], pa[AP_DE_MAX])
        c = cmds[max(i - delay_steps, 0)]
        if abs(x[X_ALPHA]) < 0.6:
            for s in range(4):
                if s == 0:
                    xs[:] = x
                elif s < 3:
                    xs[:] = x + 0.5 * dt * k[s - 1]
                else:
                    xs[:] = x + dt * k[2]
                _derivative(xs, c, phi_cmd[i], p, pa, dx, dxa, k[s])
            x = x + dt / 6.0 * (k[0] + 2.0 * k[1] + 2.0 * k[2] + k[3])
        out[i + 1, :X_CMD] = x
        out[i + 1, X_CMD] = c
    return out


@dataclass
class OracleProblem:
    """The truth, the reference and the actuators of one oracle computation."""

    truth: np.ndarray
    x0: np.ndarray
    t: np.ndarray
    h_d: np.ndarray
    hdot_d: np.ndarray
    V_d: np.ndarray
    actuators: np.ndarray
    de_0: float
    dt: float
    delay_steps: int
    alpha_knots: np.ndarray
    phi_knots: np.ndarray

    def trajectory(self, u: np.ndarray, k_a: float, k_q: float) -> np.ndarray:
        """The trajectory of the parameters ``u`` (alpha_r knots in deg, then fuel knots)."""
        na = len(self.alpha_knots)
        alpha_r = np.interp(self.t, self.alpha_knots, np.radians(u[:na]))
        phi = np.interp(self.t, self.phi_knots, u[na:])
        return oracle_trajectory(alpha_r, np.gradient(alpha_r, self.dt), phi, self.x0,
                                 self.truth, self.actuators, self.dt, self.de_0,
                                 self.delay_steps, k_a, k_q)

    @property
    def servo(self) -> bool:
        """Whether the elevator is the servo (otherwise the limited command acts at once)."""
        return bool(self.actuators[AP_DE_DYNAMIC] > 0.5)

    def peak(self, X: np.ndarray) -> float:
        """Peak |h - h_d| (ft) over the horizon."""
        return float(np.abs(X[:, X_H] - self.h_d).max())

    def cost(self, u: np.ndarray, k_a: float, k_q: float) -> float:
        """A smooth peak (16-norm of the sampled |e_h|) plus penalties of the constraints."""
        X = self.trajectory(u, k_a, k_q)
        e_h = X[::SAMPLE, X_H] - self.h_d[::SAMPLE]
        e_V = X[::SAMPLE, X_V] - self.V_d[::SAMPLE]
        hdot_err = X[-1, X_V] * math.sin(X[-1, X_GAMMA]) - self.hdot_d[-1]
        de_end = math.degrees(X[-1, X_DE] if self.servo else X[-1, X_CMD])
        penalty = 10.0 * np.sum(np.maximum(np.abs(e_V) - E_V_MAX, 0.0) ** 2)
        penalty += 10.0 * max(abs(hdot_err) - HDOT_END, 0.0) ** 2
        penalty += 10.0 * max(abs(math.degrees(X[-1, X_Q])) - Q_END_DEG, 0.0) ** 2
        penalty += 10.0 * max(de_end - DE_END_DEG, 0.0) ** 2
        penalty += float(np.sum(np.maximum(np.degrees(X[:, X_ALPHA]) - 8.0, 0.0)))
        return float(np.mean(np.abs(e_h) ** 16) ** (1.0 / 16.0)) + penalty


def build_problem(scenario: str, case: str, profile: str, horizon: float,
                  preset: str = "robust-ins", dt: float = DT) -> tuple[OracleProblem, object]:
    """The oracle problem, and the preset's own run over the horizon (the first start); the
    truth, the initial state and the actuator block's parameters are the prepared run's own.
    ``dt`` is the RK4 step (s; the computation delay must be a whole number of steps)."""
    sc = load_scenario(scenario).replace(uncertainty=case, duration=horizon + 1.0,
                                         output_dt=0.005, settle_time=1.0)
    prepared = prepare(None, RobustController(load_robust(preset)), sc, profile=profile)
    run = run_prepared(prepared)
    prof = prepared.profile
    delay = 1.0 / prof.flight_computer.rate if prof.flight_computer.computation_delay else 0.0
    if abs(delay / dt - round(delay / dt)) > 1e-9:
        raise ValueError(f"dt = {dt} s must divide the computation delay {delay} s")
    t = np.arange(int(round(horizon / dt)) + 1) * dt
    tr = run["t"]
    problem = OracleProblem(
        truth=prepared.p_truth, x0=prepared.z0[Z_PLANT:Z_ACT].copy(), t=t,
        h_d=np.interp(t, tr, run["h_d"]), hdot_d=np.interp(t, tr, run["hdot_d"]),
        V_d=np.interp(t, tr, run["V_d"]), actuators=prepared.blocks[1].copy(),
        de_0=float(run["delta_e"][0]), dt=dt, delay_steps=int(round(delay / dt)),
        alpha_knots=np.arange(0.0, horizon + 1e-9, ALPHA_KNOT),
        phi_knots=np.arange(0.0, horizon + 1e-9, PHI_KNOT))
    return problem, run


def first_guess(problem: OracleProblem, run, k_a: float, k_q: float) -> np.ndarray:
    """The alpha_r and fuel knots that make the feedback repeat the preset's run."""
    tr = run["t"]
    alpha, q = run["alpha"], run["q"]
    de = run["delta_e_cmd"] if problem.servo else run["delta_e"]
    alpha_r = alpha + k_q * (q - np.gradient(alpha, tr)) / k_a - (de - problem.de_0) / k_a
    return np.r_[np.degrees(np.interp(problem.alpha_knots, tr, alpha_r)),
                 np.interp(problem.phi_knots, tr, run["phi"])]


def optimise(problem: OracleProblem, u0: np.ndarray, k_a: float, k_q: float,
             rounds: int = 3, maxiter: int = 400) -> np.ndarray:
    """L-BFGS-B (forward-difference gradient) on the cost, restarted ``rounds`` times."""
    na = len(problem.alpha_knots)
    bounds = [(a - 3.0, a + 3.0) for a in u0[:na]] + [(0.05, 1.2)] * (len(u0) - na)

    def fun(u):
        f0 = problem.cost(u, k_a, k_q)
        grad = np.empty(len(u))
        for i in range(len(u)):
            w = u.copy()
            w[i] += 1e-4
            grad[i] = (problem.cost(w, k_a, k_q) - f0) / 1e-4
        return f0, grad

    u = u0
    for _ in range(rounds):
        u = minimize(fun, u, jac=True, method="L-BFGS-B", bounds=bounds,
                     options=dict(maxiter=maxiter)).x
    return u


def summary(problem: OracleProblem, X: np.ndarray) -> dict[str, float]:
    """Peak errors and extremes of a trajectory, in ft, ft/s and deg."""
    return {"peak_e_h": problem.peak(X),
            "peak_e_V": float(np.abs(X[:, X_V] - problem.V_d).max()),
            "alpha_max": math.degrees(X[:, X_ALPHA].max()),
            "q_max": math.degrees(X[:, X_Q].max()),
            "de_max": math.degrees((X[:, X_DE] if problem.servo else X[:, X_CMD]).max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="paper-prefilters-0.06")
    ap.add_argument("--case", default="minus30", choices=("nominal", "plus30", "minus30"))
    ap.add_argument("--profile", default="realistic", choices=("ideal", "realistic"))
    ap.add_argument("--horizon", type=float, default=2.5, help="s (default 2.5)")
    ap.add_argument("--controller", default="robust-ins", choices=("robust", "robust-ins"),
                    help="the preset whose run is compared (and is the first start)")
    ap.add_argument("--table", action="store_true",
                    help="also print the best flight every 0.1 s")
    args = ap.parse_args()
    problem, run = build_problem(args.scenario, args.case, args.profile, args.horizon,
                                 args.controller)
    own = float(np.abs(run["h"] - run["h_d"])[run["t"] <= args.horizon].max())
    print(f"{args.scenario} {args.case}, {args.profile} loop, first {args.horizon} s "
          "(truth model known exactly, substitute coefficients of the vehicle data)")
    print(f"{args.controller}: peak |e_h| {own:.2f} ft")
    best = None
    for k_a, k_q in FEEDBACK_STARTS:
        u = optimise(problem, first_guess(problem, run, k_a, k_q), k_a, k_q)
        s = summary(problem, problem.trajectory(u, k_a, k_q))
        print(f"oracle start K_a {k_a:g}, K_q {k_q:g} s: peak |e_h| {s['peak_e_h']:.2f} ft, "
              f"|e_V| {s['peak_e_V']:.2f} ft/s, alpha max {s['alpha_max']:.2f} deg, "
              f"q max {s['q_max']:.1f} deg/s, elevator max {s['de_max']:.1f} deg", flush=True)
        if best is None or s["peak_e_h"] < best["peak_e_h"]:
            best, best_X = s, problem.trajectory(u, k_a, k_q)
            best_phi = np.interp(problem.t, problem.phi_knots, u[len(problem.alpha_knots):])
    print(f"least peak found: {best['peak_e_h']:.2f} ft")
    if args.table:
        X, de = best_X, best_X[:, X_DE] if problem.servo else best_X[:, X_CMD]
        print("t (s) | e_h (ft) | e_V (ft/s) | alpha (deg) | q (deg/s) | elevator (deg) | phi")
        for i in range(0, len(problem.t), 100):
            print(f"{problem.t[i]:.1f} | {X[i, X_H] - problem.h_d[i]:.2f} | "
                  f"{X[i, X_V] - problem.V_d[i]:.2f} | {math.degrees(X[i, X_ALPHA]):.2f} | "
                  f"{math.degrees(X[i, X_Q]):.1f} | {math.degrees(de[i]):.1f} | "
                  f"{best_phi[i]:.2f}")


if __name__ == "__main__":
    main()
