"""Is a lost random30 draw lost by the vehicle or by the controller? (issue 13, docs/robust.md)

For each draw ``SEED:INDEX`` of the paper scenario it prints:

1. the truth model's level-trim elevator at the start (the vehicle starts at the nominal trim);
2. the *reaction budget*: the latest time t_r at which commanding the elevator's nose-down limit
   (and holding the nominal trim elevator until then) still stops the nose-up divergence --
   alpha turns back 0.5 deg below its start before reaching the envelope's 10 deg. It is
   computed on the truth's equations of motion alone (no controller), with an instant elevator
   (``ideal``) and with the ``realistic`` profile's servo, rate limit and one-sample delay. A
   positive budget means some admissible elevator history keeps the vehicle;
3. the ``robust`` (or, with ``--controller robust-ins``, the ``robust-ins``) controller's
   outcome in both profiles with its nominal model, with the truth's
   pitching-moment coefficients (CM_*) in its model, with only the truth's elevator
   effectiveness (CM_de) and with the whole truth model: which knowledge the controller lacks.

Run: ``python examples/robust_feasibility.py 1:47 1:205 2:84`` (a few seconds per draw).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.integrate import solve_ivp

from fahv.control.robust import RobustController
from fahv.control.robust_settings import ROBUST_PRESETS, load_robust
from fahv.sim.montecarlo import MonteCarloStudy, draw_run, run_seed
from fahv.sim.profiles import load_profile
from fahv.sim.run import actuator_parameters, prepare, run_prepared
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.actuators import AP_DE_MAX, actuator_derivatives, actuator_positions
from fahv.vehicle.eom import plant_rhs
from fahv.vehicle.parameters import default_parameters
from fahv.vehicle.trim import trim_level
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

ALPHA_MAX_DEG = 10.0       # the envelope's upper angle of attack
TURN_BACK_DEG = 0.5        # alpha back this far below its start: the divergence is stopped


def recovers(truth, x0, phi0, de0, t_r: float, profile, T: float = 2.5) -> bool:
    """Nominal trim elevator until t_r, then the nose-down limit: does alpha turn back?

    The actuators are the loop's own block (:mod:`fahv.vehicle.actuators`) with the profile's
    parameters; the fuel ratio is held at ``phi0``."""
    p = truth.to_array()
    pa = actuator_parameters(profile, default_parameters())
    delay = 1.0 / profile.flight_computer.rate if profile.flight_computer.computation_delay else 0.0
    target = pa[AP_DE_MAX]
    dx, dxa = np.empty(11), np.empty(3)

    def f(t, s):
        cmd = target if t >= t_r + delay else de0
        phi, de = actuator_positions(s[11:], phi0, cmd, pa)
        plant_rhs(s[:11], phi, de, p, dx)
        actuator_derivatives(s[11:], phi0, cmd, pa, dxa)
        return np.r_[dx, dxa]

    def too_high(t, s):
        return math.degrees(s[3]) - ALPHA_MAX_DEG
    too_high.terminal = True

    def turned_back(t, s):
        return math.degrees(s[3] - x0[3]) + TURN_BACK_DEG
    turned_back.terminal = True
    turned_back.direction = -1
    sol = solve_ivp(f, (0.0, T), np.r_[x0, de0, 0.0, phi0], max_step=0.002, rtol=1e-8,
                    atol=1e-10, events=[too_high, turned_back])
    return sol.status == 1 and len(sol.t_events[1]) > 0


def reaction_budget(truth, x0, phi0, de0, profile) -> float:
    """Latest t_r (s, to 1 ms) at which full nose-down elevator still recovers; -1 if none."""
    if not recovers(truth, x0, phi0, de0, 0.0, profile):
        return -1.0
    lo, hi = 0.0, 1.5
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if recovers(truth, x0, phi0, de0, mid, profile) else (lo, mid)
    return lo


def outcome(model, truth, seed, index, scenario, profile_name, preset: str = "robust") -> str:
    """'kept' or 'lost at t s' for ``preset`` (``robust`` or ``robust-ins``) flying ``truth``
    with ``model`` as its known model."""
    run = prepare(model, RobustController(load_robust(preset)), scenario,
                  profile=load_profile(profile_name), truth=truth, noise_key=(seed, index),
                  check_step=False)
    r = run_prepared(run)
    return "kept" if r.completed else f"lost at {r.t[-1]:.2f} s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("draws", nargs="+", help="SEED:INDEX of a random30 draw")
    ap.add_argument("--controller", default="robust", choices=ROBUST_PRESETS,
                    help="the preset flown in the model columns")
    args = ap.parse_args()
    vehicle = default_parameters()
    sc = paper_scenario()
    ist = sc.initial_state
    x0 = ist.as_array()
    nominal_trim = trim_level(ist.V, ist.h, vehicle)
    profiles = {"ideal": load_profile("ideal"), "realistic": load_profile("realistic")}
    print("| draw | truth trim elevator (deg) | reaction budget ideal / realistic (ms) | "
          "profile | nominal model | + truth CM_* | + truth CM_de only | truth model |")
    print("| --- | ---: | --- | --- | --- | --- | --- | --- |")
    for spec in args.draws:
        seed, index = map(int, spec.split(":"))
        truth, _, _ = draw_run(MonteCarloStudy(n_runs=index + 1, seed=seed), index, vehicle,
                               RobustController(), sc, None)
        case = uncertainty_case("random30", run_seed(seed, index))
        models = {"nominal": vehicle,
                  "CM": apply_perturbation(vehicle, {k: v for k, v in case.items()
                                                     if k.startswith("CM")}),
                  "CM_de": apply_perturbation(vehicle, {"CM_de": case["CM_de"]}),
                  "truth": truth}
        trim_de = math.degrees(trim_level(ist.V, ist.h, truth).delta_e)
        budgets = [reaction_budget(truth, x0, nominal_trim.phi, nominal_trim.delta_e, p)
                   for p in profiles.values()]
        budget = " / ".join("none" if b < 0 else f"{1000 * b:.0f}" for b in budgets)
        for prof in profiles:
            cells = [outcome(m, truth, seed, index, sc, prof, args.controller)
                     for m in models.values()]
            print(f"| {seed}:{index} | {trim_de:.1f} | {budget} | {prof} | " + " | ".join(cells)
                  + " |", flush=True)


if __name__ == "__main__":
    main()
