"""The FAHV plant: parameters, forces, equations of motion, trim, linearisation, envelope.

The light modules are imported here; :mod:`fahv.vehicle.iosys` (python-control) and
:mod:`fahv.vehicle.report` load on first use of their names.
"""

from fahv.vehicle.envelope import (
    Envelope, actuator_check, envelope_check, envelope_message, envelope_violation, input_check,
)
from fahv.vehicle.eom import INPUT_NAMES, N_STATES, STATE_NAMES, plant_derivatives, plant_rhs
from fahv.vehicle.forces import aero_forces, forces_and_moments
from fahv.vehicle.linearise import linearise, open_loop_poles, trim_and_linearise
from fahv.vehicle.parameters import (
    ParameterError, VehicleParameters, default_parameters, load_parameters, rigid_variant,
)
from fahv.vehicle.trim import TrimError, TrimResult, static_bending, trim_level
from fahv.vehicle.uncertainty import (
    UNCERTAINTY_CASES, apply_perturbation, net_direct_lift, uncertainty_case,
)

__all__ = [
    "Envelope", "actuator_check", "envelope_check", "envelope_message", "envelope_violation",
    "input_check", "INPUT_NAMES", "N_STATES", "STATE_NAMES", "plant_derivatives", "plant_rhs",
    "aero_forces", "forces_and_moments", "linearise", "open_loop_poles", "trim_and_linearise",
    "ParameterError", "VehicleParameters", "default_parameters", "load_parameters",
    "rigid_variant", "TrimError", "TrimResult", "static_bending", "trim_level",
    "UNCERTAINTY_CASES", "apply_perturbation", "net_direct_lift", "uncertainty_case",
    "plant_iosys", "trim_report",
]

_LAZY = {"plant_iosys": "fahv.vehicle.iosys", "trim_report": "fahv.vehicle.report"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fahv.vehicle' has no attribute {name!r}")
