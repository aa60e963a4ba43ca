import pytest

from fahv.sim.run import simulate
from fahv.sim.scenario import paper_scenario


@pytest.fixture(scope="session")
def paper_runs():
    """The default preset flown through the paper scenario for the three study cases."""
    return {case: simulate(controller="default", scenario=paper_scenario(uncertainty=case))
            for case in ("nominal", "plus30", "minus30")}
