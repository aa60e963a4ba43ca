"""The FAHV plant as a python-control ``NonlinearIOSystem``.

>>> import control
>>> from fahv.vehicle.iosys import plant_iosys
>>> sys = plant_iosys()                      # default parameter set
>>> sys.state_labels[:5], sys.input_labels
(['V', 'h', 'gamma', 'alpha', 'q'], ['phi', 'delta_e'])
>>> heavy = plant_iosys({"m": 160.0}, outputs="measured", actuator_limits=True)
>>> heavy.output_labels
['V', 'h', 'q']

States are named as :data:`fahv.vehicle.eom.STATE_NAMES`, inputs ``phi`` and ``delta_e``. The
outputs are the full state (default), the measured ``V, h, q`` (``outputs="measured"``) or any
list of state names. The parameter set travels in the system's ``params`` dictionary under the
key ``"vehicle"`` (a :class:`VehicleParameters` or its flat array); named coefficients override
it, when the system is made (``plant_iosys({"m": 160.0})``) or per call
(``control.input_output_response(sys, T, U, X0, params={"m": 160.0})``). An unknown name is an
error that lists the allowed names. With ``actuator_limits`` the inputs are saturated to the
actuator limits of an :class:`~fahv.vehicle.envelope.Envelope` before they reach the plant. The
update function evaluates the same compiled kernel as the rest of the package
(:func:`fahv.vehicle.eom.plant_rhs`).
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

import control

from fahv.vehicle.envelope import Envelope
from fahv.vehicle.eom import INPUT_NAMES, N_STATES, STATE_NAMES, plant_rhs
from fahv.vehicle.parameters import (
    I_CL_DC, I_CL_DE, I_K_EC, LAYOUT, N_PARAMS, PARAMETER_NAMES, ParameterError, VehicleParameters,
    default_parameters,
)

__all__ = ["plant_iosys", "PARAMS_KEY", "MEASURED_OUTPUTS", "OUTPUT_CHOICES", "saturation_limits"]

#: Key of the parameter set in the system's ``params`` dictionary.
PARAMS_KEY = "vehicle"
#: The outputs the controller measures (``outputs="measured"``).
MEASURED_OUTPUTS = ("V", "h", "q")
#: Named output selections of :func:`plant_iosys`.
OUTPUT_CHOICES = ("state", "measured")
#: Names that may override a coefficient of the parameter set (``k_ec`` included).
OVERRIDE_NAMES = tuple(PARAMETER_NAMES) + ("k_ec",)

# VehicleParameters (+ overrides) -> flat array, keyed by identity (the sets are immutable).
_ARRAY_CACHE: dict[tuple, tuple[VehicleParameters, np.ndarray]] = {}


def _unknown(keys: Sequence[str], where: str, hint: str = "") -> ParameterError:
    return ParameterError(
        f"{where}: unknown parameter name(s) {sorted(keys)}; allowed: '{PARAMS_KEY}' (a "
        f"VehicleParameters or its flat array) or a coefficient name {list(OVERRIDE_NAMES)}{hint}")


def _freeze(value: Any) -> tuple:
    return tuple(float(v) for v in np.ravel(np.asarray(value, dtype=float)))


def _override_array(p: np.ndarray, overrides: Mapping[str, Any]) -> np.ndarray:
    """Write named coefficients into a copy of a flat parameter array (checked name, length)."""
    p = np.array(p, dtype=float)
    for name, value in overrides.items():
        sl = LAYOUT[name]
        try:
            flat = np.ravel(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise ParameterError(f"parameter '{name}' must be numeric, got {value!r}") from None
        if flat.size != sl.stop - sl.start:
            raise ParameterError(f"parameter '{name}' must have {sl.stop - sl.start} value(s), "
                                 f"got {flat.size}")
        if not np.all(np.isfinite(flat)):
            raise ParameterError(f"parameter '{name}' must be finite, got {value!r}")
        p[sl] = flat
    if "k_ec" not in overrides and ({"CL_de", "CL_dc"} & set(overrides)):
        p[I_K_EC] = 0.0 if p[I_CL_DC] == 0.0 else -p[I_CL_DE] / p[I_CL_DC]
    return p


def _param_array(value: Any, overrides: Mapping[str, Any] | None = None) -> np.ndarray:
    """Flat parameter array of ``value`` (a set or an array) with ``overrides`` applied."""
    if isinstance(value, VehicleParameters):
        key = (id(value),) + tuple(sorted((k, _freeze(v)) for k, v in (overrides or {}).items()))
        hit = _ARRAY_CACHE.get(key)
        if hit is not None and hit[0] is value:
            return hit[1]
        arr = (value.replace(**dict(overrides)) if overrides else value).to_array()
        if len(_ARRAY_CACHE) > 64:
            _ARRAY_CACHE.clear()
        _ARRAY_CACHE[key] = (value, arr)
        return arr
    if isinstance(value, Mapping):
        raise ParameterError(
            f"params['{PARAMS_KEY}'] must be a VehicleParameters or its flat array, got a "
            f"mapping; give coefficient overrides as separate keys, e.g. params={{'m': 160.0}}")
    arr = np.ascontiguousarray(value, dtype=float)
    if arr.shape != (N_PARAMS,):
        raise ParameterError(f"params['{PARAMS_KEY}'] as an array must have shape ({N_PARAMS},), "
                             f"got {arr.shape}")
    return _override_array(arr, overrides) if overrides else arr


def saturation_limits(envelope: Envelope, k_ec: float) -> tuple[float, float, float, float]:
    """Input limits ``(phi_lo, phi_hi, delta_e_lo, delta_e_hi)`` of the ganged plant.

    The elevator range is the envelope's ``delta_e`` limits intersected with the elevator values
    for which the ganged canard ``delta_c = k_ec delta_e`` stays within its own limits.

    Parameters
    ----------
    envelope : Envelope
        Source of ``phi_act_min/max``, ``delta_e_min/max`` and ``delta_c_min/max`` (rad).
    k_ec : float
        Elevator-to-canard gearing of the plant.

    Returns
    -------
    tuple of float
        Fuel equivalence ratio and elevator limits (rad).
    """
    de_lo, de_hi = envelope.delta_e_min, envelope.delta_e_max
    if k_ec != 0.0:
        dc_lo, dc_hi = sorted((envelope.delta_c_min / k_ec, envelope.delta_c_max / k_ec))
        de_lo, de_hi = max(de_lo, dc_lo), min(de_hi, dc_hi)
    return envelope.phi_act_min, envelope.phi_act_max, de_lo, de_hi


def _make_functions(out_index: np.ndarray | None, envelope: Envelope | None, strict: bool):
    def current_array(params: Mapping[str, Any]) -> np.ndarray:
        overrides = {k: v for k, v in params.items() if k != PARAMS_KEY}
        unknown = [k for k in overrides if k not in LAYOUT]
        if unknown:
            if strict:
                raise _unknown(unknown, "plant_iosys parameters",
                               "; if other blocks of an interconnection own these names, make "
                               "the plant with plant_iosys(..., other_params='ignore')")
            overrides = {k: v for k, v in overrides.items() if k in LAYOUT}
        return _param_array(params[PARAMS_KEY], overrides)

    def updfcn(t, x, u, params):
        p = current_array(params)
        u = np.asarray(u, dtype=float).reshape(-1)
        phi, delta_e = float(u[0]), float(u[1])
        if envelope is not None:
            phi_lo, phi_hi, de_lo, de_hi = saturation_limits(envelope, float(p[I_K_EC]))
            phi = min(max(phi, phi_lo), phi_hi)
            delta_e = min(max(delta_e, de_lo), de_hi)
        dx = np.empty(N_STATES)
        plant_rhs(np.ascontiguousarray(x, dtype=float), phi, delta_e, p, dx)
        return dx

    if out_index is None:
        return updfcn, None

    def outfcn(t, x, u, params):
        return np.asarray(x, dtype=float).reshape(-1)[out_index]

    return updfcn, outfcn


def _output_names(outputs: str | Sequence[str] | None) -> list[str]:
    if outputs is None or (isinstance(outputs, str) and outputs == "state"):
        return list(STATE_NAMES)
    if isinstance(outputs, str):
        if outputs == "measured":
            return list(MEASURED_OUTPUTS)
        raise ParameterError(f"plant_iosys: outputs = {outputs!r}; allowed: {list(OUTPUT_CHOICES)}"
                             f" or a list of state names {list(STATE_NAMES)}")
    names = list(outputs)
    bad = [n for n in names if n not in STATE_NAMES]
    if bad or not names or len(set(names)) != len(names):
        raise ParameterError(f"plant_iosys: outputs = {names!r}; each must be one state name of "
                             f"{list(STATE_NAMES)}, at least one and none twice")
    return names


def plant_iosys(params: VehicleParameters | np.ndarray | Mapping[str, Any] | None = None,
                name: str = "fahv", *, outputs: str | Sequence[str] | None = None,
                actuator_limits: bool | Envelope = False, other_params: str = "error"
                ) -> control.NonlinearIOSystem:
    """The open-loop plant (1)-(11), ganged canard, as a python-control ``NonlinearIOSystem``.

    Parameters
    ----------
    params : VehicleParameters, ndarray or mapping, optional
        The parameter set (default :func:`~fahv.vehicle.parameters.default_parameters`) or its
        flat array, stored as ``sys.params["vehicle"]``. A mapping holds named coefficient
        overrides (``{"m": 160.0, "CL_a": 5.0}``, any name of
        :data:`~fahv.vehicle.parameters.PARAMETER_NAMES` or ``k_ec``) applied to the set under
        its optional key ``"vehicle"`` (default: the shipped set); the changed set is stored.
    name : str
        System name.
    outputs : {"state", "measured"} or sequence of str, optional
        ``"state"`` (default): the 11 states; ``"measured"``: ``V, h, q``, what the controller
        reads; or a list of state names in the order wanted.
    actuator_limits : bool or Envelope
        ``True`` saturates ``phi`` and ``delta_e`` to the actuator limits of the default
        :class:`~fahv.vehicle.envelope.Envelope` (the elevator also so that the ganged canard
        stays within its limits, see :func:`saturation_limits`); an ``Envelope`` uses its limits.
        ``False`` (default): no saturation.
    other_params : {"error", "ignore"}
        What the update function does with a parameter key that is not a coefficient name when
        called (for example ``params={"mass": 1}`` in ``input_output_response``): ``"error"``
        (default) raises :class:`~fahv.vehicle.parameters.ParameterError`; ``"ignore"`` skips it,
        for an interconnection whose other blocks have parameters of their own (python-control
        passes every block's parameters to every block).

    Returns
    -------
    control.NonlinearIOSystem
        11 states named as :data:`~fahv.vehicle.eom.STATE_NAMES`, inputs ``phi`` and
        ``delta_e``, the selected outputs.

    Raises
    ------
    ParameterError
        On an unknown coefficient name, a bad override value, an unknown output selection or a
        bad ``other_params``; the message names the key and what is allowed.
    """
    if not hasattr(control, "nlsys"):  # pragma: no cover - environment problem
        raise ImportError(
            f"the module 'control' found at {getattr(control, '__file__', '?')} is not "
            "python-control >= 0.10: a directory named 'control' with an __init__.py on sys.path "
            "(for example tests/control when tests/ is on sys.path) shadows it")
    if other_params not in ("error", "ignore"):
        raise ParameterError(f"plant_iosys: other_params = {other_params!r}; allowed: "
                             "['error', 'ignore']")
    if isinstance(params, Mapping):
        overrides = {k: v for k, v in params.items() if k != PARAMS_KEY}
        unknown = [k for k in overrides if k not in LAYOUT]
        if unknown:
            raise _unknown(unknown, "plant_iosys(params=...)")
        base = params.get(PARAMS_KEY)
        base = default_parameters() if base is None else base
        if isinstance(base, VehicleParameters):
            params = base.replace(**overrides) if overrides else base
        else:
            params = _param_array(base, overrides)
    elif params is None:
        params = default_parameters()
    else:
        _param_array(params)          # validate an array's shape now, not at the first call
    if actuator_limits is True:
        envelope: Envelope | None = Envelope()
    elif actuator_limits is False or actuator_limits is None:
        envelope = None
    elif isinstance(actuator_limits, Envelope):
        envelope = actuator_limits
    else:
        raise ParameterError(f"plant_iosys: actuator_limits = {actuator_limits!r}; allowed: "
                             "True, False or an Envelope")
    out_names = _output_names(outputs)
    out_index = None if out_names == list(STATE_NAMES) else np.array(
        [STATE_NAMES.index(n) for n in out_names])
    updfcn, outfcn = _make_functions(out_index, envelope, other_params == "error")
    return control.nlsys(
        updfcn, outfcn, states=list(STATE_NAMES), inputs=list(INPUT_NAMES),
        outputs=out_names, name=name, params={PARAMS_KEY: params},
    )
