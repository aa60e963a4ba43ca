"""The FAHV plant as a python-control ``NonlinearIOSystem``.

>>> import control
>>> from fahv.vehicle.iosys import plant_iosys
>>> sys = plant_iosys()                      # default parameter set
>>> sys.state_labels[:5], sys.input_labels
(['V', 'h', 'gamma', 'alpha', 'q'], ['phi', 'delta_e'])

States are named as :data:`fahv.vehicle.eom.STATE_NAMES`, inputs ``phi`` and ``delta_e``, and the
outputs are the full state with the same names. The parameter set travels in the system's
``params`` dictionary under the key ``"vehicle"`` (a :class:`VehicleParameters` or its flat
array), so it can be changed per call, e.g. ``control.input_output_response(sys, T, U, X0,
params={"vehicle": other})``. The update function evaluates the same compiled kernel as the rest
of the package (:func:`fahv.vehicle.eom.plant_rhs`).
"""

from __future__ import annotations

import numpy as np

import control

from fahv.vehicle.eom import INPUT_NAMES, N_STATES, STATE_NAMES, plant_rhs
from fahv.vehicle.parameters import VehicleParameters, default_parameters

__all__ = ["plant_iosys", "PARAMS_KEY"]

#: Key of the parameter set in the system's ``params`` dictionary.
PARAMS_KEY = "vehicle"

# VehicleParameters -> flat array, keyed by identity (the sets are immutable).
_ARRAY_CACHE: dict[int, tuple[VehicleParameters, np.ndarray]] = {}


def _param_array(value) -> np.ndarray:
    if isinstance(value, VehicleParameters):
        hit = _ARRAY_CACHE.get(id(value))
        if hit is not None and hit[0] is value:
            return hit[1]
        arr = value.to_array()
        if len(_ARRAY_CACHE) > 64:
            _ARRAY_CACHE.clear()
        _ARRAY_CACHE[id(value)] = (value, arr)
        return arr
    return np.ascontiguousarray(value, dtype=float)


def _updfcn(t, x, u, params):
    p = _param_array(params[PARAMS_KEY])
    dx = np.empty(N_STATES)
    u = np.asarray(u, dtype=float).reshape(-1)
    plant_rhs(np.ascontiguousarray(x, dtype=float), float(u[0]), float(u[1]), p, dx)
    return dx


def plant_iosys(params: VehicleParameters | np.ndarray | None = None, name: str = "fahv"
                ) -> control.NonlinearIOSystem:
    """The open-loop plant (1)-(11), ganged canard, as a python-control ``NonlinearIOSystem``.

    Parameters
    ----------
    params : VehicleParameters or ndarray, optional
        Parameter set (default :func:`~fahv.vehicle.parameters.default_parameters`), stored as
        ``sys.params["vehicle"]``.
    name : str
        System name.

    Returns
    -------
    control.NonlinearIOSystem
        11 states and 11 outputs named as :data:`~fahv.vehicle.eom.STATE_NAMES`, inputs
        ``phi`` and ``delta_e``.
    """
    if not hasattr(control, "nlsys"):  # pragma: no cover - environment problem
        raise ImportError(
            f"the module 'control' found at {getattr(control, '__file__', '?')} is not "
            "python-control >= 0.10: a directory named 'control' with an __init__.py on sys.path "
            "(for example tests/control when tests/ is on sys.path) shadows it")
    if params is None:
        params = default_parameters()
    return control.nlsys(
        _updfcn, None, states=list(STATE_NAMES), inputs=list(INPUT_NAMES),
        outputs=list(STATE_NAMES), name=name, params={PARAMS_KEY: params},
    )
