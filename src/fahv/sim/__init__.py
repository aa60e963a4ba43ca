"""Closed-loop simulation: scenarios, the compiled closed loop, runs and results."""

from fahv.sim.run import SavedRun, load_run, prepare, simulate
from fahv.sim.results import SimulationResult
from fahv.sim.scenario import Scenario, load_scenario, paper_scenario

__all__ = ["simulate", "prepare", "load_run", "SavedRun", "SimulationResult", "Scenario",
           "paper_scenario", "load_scenario"]
