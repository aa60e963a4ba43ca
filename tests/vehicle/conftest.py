"""Shared fixtures of the vehicle tests."""

from __future__ import annotations

import os
import sys

import pytest

# The helper module ``vehicle_reference`` sits beside the tests; make it importable under every
# pytest import mode (``prepend`` does this itself, ``importlib`` does not).
_HERE = os.path.dirname(os.path.abspath(__file__))
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)

from fahv.vehicle.parameters import default_parameters, rigid_variant
from fahv.vehicle.trim import trim_level
from vehicle_reference import H_REF, V_REF, V_RIGID  # noqa: E402


@pytest.fixture(scope="session")
def params():
    return default_parameters()


@pytest.fixture(scope="session")
def rigid():
    return rigid_variant()


@pytest.fixture(scope="session")
def trim_ref(params):
    return trim_level(V_REF, H_REF, params)


@pytest.fixture(scope="session")
def trim_rigid(rigid):
    return trim_level(V_RIGID, H_REF, rigid)


@pytest.fixture(scope="session")
def toml_text():
    """Text of the shipped parameter file (tests edit it to make bad files)."""
    from importlib import resources

    return (resources.files("fahv") / "data" / "fahv-parameters.toml").read_text()
