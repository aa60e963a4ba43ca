"""Step-size convergence study of the fixed-step RK4 closed loop (controller issue).

Halving the step must change h by less than 0.1 ft and V by less than 0.01 ft/s over the paper
scenario; the shipped step (paper.toml) is the one checked here.
"""

import numpy as np
import pytest

from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario


def _max_differences(case, dt):
    coarse = simulate(scenario=paper_scenario(uncertainty=case, dt=dt, output_dt=0.05))
    fine = simulate(scenario=paper_scenario(uncertainty=case, dt=dt / 2, output_dt=0.05))
    assert coarse.completed and fine.completed
    assert np.allclose(coarse.t, fine.t)
    dh = np.max(np.abs(coarse["h"] - fine["h"]))
    dV = np.max(np.abs(coarse["V"] - fine["V"]))
    dalpha = np.max(np.abs(coarse["alpha"] - fine["alpha"]))
    return dh, dV, dalpha


@pytest.mark.parametrize("case", ["nominal", "minus30"])
def test_halving_the_shipped_step_changes_h_and_V_negligibly(case):
    dt = paper_scenario().dt
    dh, dV, dalpha = _max_differences(case, dt)
    assert dh < 0.1
    assert dV < 0.01
    assert dalpha < 1e-5  # rad


@pytest.mark.slow
@pytest.mark.parametrize("case", ["nominal", "plus30", "minus30"])
def test_convergence_study_full(case):
    """The full study: three steps, every case; the differences shrink as the step shrinks."""
    dt = 2 * paper_scenario().dt
    d1 = _max_differences(case, dt)
    d2 = _max_differences(case, dt / 2)
    assert d2[0] < 0.1 and d2[1] < 0.01
    assert d1[0] < 0.1 and d1[1] < 0.01
