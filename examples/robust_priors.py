"""Where the robust observer's start priors come from, and what the noise costs at the start.

1. The lift residual the observer (R2) starts with: the truth's flight-path rate at the nominal
   trim the vehicle starts from, over the random30 draws of each study seed, and for the +/-30 %
   cases (the 1-sigma of ``observer.initial_lift`` is set against it).
2. The noise floor: the nominal vehicle (no model error) flown by the preset in the ``realistic``
   profile with ``--noise-runs`` noise keys for 6 s: the largest altitude error of each run. With
   an exact model, what the run loses of the 5 ft altitude budget is the start through 1 ft of
   altitude noise.

Run: ``python examples/robust_priors.py`` (about 20 s; ``--seed 1 --seed 2`` by default).
``--set observer.initial_lift=0.003`` flies part 2 with a changed setting.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from fahv.control.robust import RobustController
from fahv.control.robust_settings import load_robust
from fahv.sim.montecarlo import MonteCarloStudy, draw_run
from fahv.sim.profiles import load_profile
from fahv.sim.run import prepare, run_prepared
from fahv.sim.scenario import paper_scenario
from fahv.vehicle.eom import N_STATES, STATE_NAMES, plant_rhs
from fahv.vehicle.parameters import default_parameters
from fahv.vehicle.trim import trim_level
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

GAMMA = STATE_NAMES.index("gamma")


def start_residual(truth, x0, trim) -> float:
    """The truth's flight-path rate (rad/s) at the nominal trim: the lift the model lacks."""
    dx = np.empty(N_STATES)
    plant_rhs(x0, trim.phi, trim.delta_e, truth.to_array(), dx)
    return float(dx[GAMMA])


def with_settings(settings, items: list[str]):
    """``settings`` with ``group.field=value`` items applied (numbers and true/false), validated."""
    changes = {}
    for item in items:
        key, value = item.split("=", 1)
        parsed = {"true": True, "false": False}.get(value.lower())
        changes[key.replace(".", "__")] = float(value) if parsed is None else parsed
    return settings.replace(**changes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, action="append", help="study seed (repeat)")
    ap.add_argument("--runs", type=int, default=1000, help="random30 draws per seed")
    ap.add_argument("--noise-runs", type=int, default=100, help="noise keys for part 2")
    ap.add_argument("--controller", default="robust", choices=("robust", "robust-ins"))
    ap.add_argument("--set", action="append", default=[], metavar="GROUP.KEY=VALUE")
    args = ap.parse_args()
    vehicle = default_parameters()
    sc = paper_scenario()
    ist = sc.initial_state
    x0 = ist.as_array()
    trim = trim_level(ist.V, ist.h, vehicle)
    print("1. lift residual at the start (rad/s): the truth's flight-path rate at the nominal trim")
    for case in ("plus30", "minus30"):
        d = start_residual(apply_perturbation(vehicle, uncertainty_case(case, 0)), x0, trim)
        print(f"   {case}: {d:+.2e}")
    for seed in args.seed or [1, 2]:
        d = np.array([start_residual(draw_run(MonteCarloStudy(n_runs=i + 1, seed=seed), i,
                                              vehicle, None, sc, None)[0], x0, trim)
                      for i in range(args.runs)])
        a = np.abs(d)
        print(f"   random30 seed {seed}, {args.runs} draws: 1-sigma {d.std():.2e}, median |d| "
              f"{np.median(a):.2e}, 90 % {np.percentile(a, 90):.2e}, largest {a.max():.2e}")
    settings = with_settings(load_robust(args.controller), args.set)
    short = dataclasses.replace(sc, duration=6.0, settle_time=3.0)
    peaks = np.array([run_prepared(prepare(
        vehicle, RobustController(settings), short, profile=load_profile("realistic"),
        truth=vehicle, noise_key=(99, k), check_step=False)).metrics["max_abs_e_h"]
        for k in range(args.noise_runs)])
    label = " ".join([args.controller, *args.set])
    print(f"2. noise floor: {label}, nominal vehicle, realistic "
          f"profile, {args.noise_runs} noise keys, 6 s: largest |e_h| median {np.median(peaks):.2f}"
          f" ft, 90 % {np.percentile(peaks, 90):.2f} ft, largest {peaks.max():.2f} ft")


if __name__ == "__main__":
    main()
