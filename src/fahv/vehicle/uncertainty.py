"""Aerodynamic-coefficient uncertainty of the truth model (docs/vehicle.md, "Uncertainty").

A perturbation is data: a mapping from coefficient name to its relative error ``d``; the truth model
uses ``c (1 + d)``. For a vector coefficient ``d`` may be a number (all elements) or a sequence with
one error per element. Only the T, D, L, M coefficients of (7)-(10) may be perturbed
(:data:`~fahv.vehicle.parameters.AERO_COEFFICIENTS`); the controller, observer and ``k_ec`` keep
the nominal values.
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np

from fahv.vehicle.parameters import AERO_COEFFICIENTS, ParameterError, VehicleParameters

__all__ = ["UNCERTAINTY_CASES", "uncertainty_case", "apply_perturbation", "net_direct_lift"]

UNCERTAINTY_CASES = ("nominal", "plus30", "minus30", "random30")


def uncertainty_case(name: str, seed: int | None = None, *, params: VehicleParameters | None = None,
                     level: float = 0.3) -> dict[str, float | tuple]:
    """The perturbation of a named case.

    Parameters
    ----------
    name : {"nominal", "plus30", "minus30", "random30"}
        ``nominal``: all d = 0; ``plus30``/``minus30``: all d = +/-0.3; ``random30``: each element of
        every coefficient its own draw, uniform in [-0.3, 0.3].
    seed : int, optional
        Required for ``random30``.
    params : VehicleParameters, optional
        Used only for the vector lengths (always 3 here); reserved for sets with other shapes.
    level : float
        The relative error bound (0.3 for the named cases).

    Returns
    -------
    dict
        Coefficient name -> relative error (float for scalars, tuple of 3 for vectors).
    """
    del params
    if name not in UNCERTAINTY_CASES:
        raise ParameterError(f"unknown uncertainty case {name!r}; allowed: {list(UNCERTAINTY_CASES)}")
    if name == "nominal":
        return {}
    if name in ("plus30", "minus30"):
        d = level if name == "plus30" else -level
        return {c: d for c in AERO_COEFFICIENTS}
    if seed is None:
        raise ParameterError("uncertainty case 'random30' needs an explicit integer seed")
    rng = np.random.default_rng(seed)
    out: dict[str, float | tuple] = {}
    for c in AERO_COEFFICIENTS:  # fixed order -> reproducible draws
        if c.endswith("_eta"):
            out[c] = tuple(float(v) for v in rng.uniform(-level, level, 3))
        else:
            out[c] = float(rng.uniform(-level, level))
    return out


def apply_perturbation(params: VehicleParameters, perturbation: Mapping[str, float | Sequence[float]]
                       ) -> VehicleParameters:
    """The truth-model parameter set: each named coefficient ``c`` replaced by ``c (1 + d)``.

    ``k_ec`` is kept at the nominal value (the controller's gearing does not know the error).

    Raises
    ------
    ParameterError
        If a name is not a T, D, L or M coefficient, or a vector error has the wrong length.
    """
    values = dict(params.values)
    recorded: dict[str, float | tuple] = {}
    for name, d in perturbation.items():
        if name not in AERO_COEFFICIENTS:
            raise ParameterError(
                f"cannot perturb {name!r}: only the thrust, drag, lift and moment coefficients of "
                f"(7)-(10) may be perturbed; allowed: {list(AERO_COEFFICIENTS)}"
            )
        base = values[name]
        if isinstance(base, tuple):
            dv = np.broadcast_to(np.asarray(d, dtype=float), (len(base),)) if np.ndim(d) == 0 \
                else np.asarray(d, dtype=float)
            if dv.shape != (len(base),):
                raise ParameterError(
                    f"perturbation of {name!r} must be a number or {len(base)} numbers, got {d!r}")
            values[name] = tuple(float(b * (1.0 + e)) for b, e in zip(base, dv))
            recorded[name] = tuple(float(e) for e in dv)
        else:
            if np.ndim(d) != 0:
                raise ParameterError(f"perturbation of scalar {name!r} must be a number, got {d!r}")
            values[name] = float(base * (1.0 + float(d)))
            recorded[name] = float(d)
    return dataclasses.replace(params, values=values, k_ec=params.k_ec, perturbation=recorded)


def net_direct_lift(truth: VehicleParameters) -> float:
    """Net direct lift of the ganged surfaces in the truth model, ``CL_de + k_ec CL_dc`` (1/rad).

    Zero for the nominal set; its sign decides whether a perturbed vehicle is non-minimum-phase again.
    """
    return float(truth["CL_de"] + truth.k_ec * truth["CL_dc"])
