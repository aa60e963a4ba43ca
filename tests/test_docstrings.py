"""Every argument of the public entry points is documented in its numpydoc docstring."""

import inspect

import pytest

from fahv.reproduce import reproduce_paper
from fahv.sim.montecarlo import run_monte_carlo
from fahv.sim.run import simulate
from fahv.vehicle.eom import plant_derivatives
from fahv.vehicle.parameters import load_parameters
from fahv.vehicle.uncertainty import apply_perturbation, uncertainty_case

PUBLIC = [simulate, run_monte_carlo, reproduce_paper, plant_derivatives, load_parameters,
          uncertainty_case]


@pytest.mark.parametrize("func", PUBLIC, ids=lambda f: f.__qualname__)
def test_every_argument_is_documented(func):
    doc = inspect.getdoc(func) or ""
    assert "Parameters\n----------" in doc, f"{func.__qualname__} has no Parameters section"
    section = doc.split("Parameters\n----------", 1)[1]
    for name in inspect.signature(func).parameters:
        assert f"\n{name} :" in "\n" + section or any(
            line.startswith(name) and (":" in line or "," in line)
            for line in section.splitlines()), f"{func.__qualname__}: '{name}' is undocumented"


def test_apply_perturbation_documents_its_errors():
    assert "Raises" in (inspect.getdoc(apply_perturbation) or "")
