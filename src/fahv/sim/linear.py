"""The closed loop linearised about a point of a run, as a python-control ``StateSpace``.

The closed-loop state ``z`` (plant, actuators, sensor lags, gust filter, reference prefilters,
the controller's state with its adaptive weights; layout in :mod:`fahv.sim.loop`) obeys
``zdot = F(t, z, c)`` with ``c = [V_cmd, h_cmd]`` the commands into the reference prefilters.
:func:`linearise_closed_loop` re-integrates the run to the step nearest ``t`` and takes the
Jacobians ``A = dF/dz`` and ``B = dF/dc`` there by central differences of the same right-hand
side the compiled loop integrates (evaluated from Python), step ``j`` being
``eps * max(|z_j|, s_j)`` with ``s_j`` a typical magnitude of the state (as
:func:`fahv.vehicle.linearise.linearise` does for the plant). The outputs are any closed-loop
states (default the true ``V`` and ``h``), so ``D = 0``.

The result describes small deviations from the run near ``t``: a run is a trajectory, not an
equilibrium (the commands step, the weights adapt), so the model is a frozen-time snapshot of a
time-varying linearisation and holds for a short time around ``t`` (the tests compare a step of
the model with the difference of two nonlinear runs). Only continuous flight computers without
sensor delays are linearised (a sampled computer or a delay buffer is not a function of ``z``);
saturated actuators, the rate limit and the switching of the type reduction make ``F``
non-smooth at some points, where the difference quotient is a one-sided mix.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from fahv.config import ConfigError, show
from fahv.control.references import RP_H_CMD0, RP_V_CMD0
from fahv.sim import loop as lp
from fahv.vehicle.linearise import DEFAULT_EPS, TYPICAL_MAGNITUDES

__all__ = ["linearise_closed_loop", "closed_loop_jacobians", "ClosedLoopPoint",
           "operating_run", "INPUT_NAMES", "typical_magnitudes"]

#: Inputs of the linear model: the V and h commands into the reference prefilters (ft/s, ft).
INPUT_NAMES = ("V_cmd", "h_cmd")
_INPUT_INDEX = {"V_cmd": RP_V_CMD0, "h_cmd": RP_H_CMD0}
_INPUT_SCALE = {"V_cmd": 1000.0, "h_cmd": 1000.0}


@dataclasses.dataclass(frozen=True)
class ClosedLoopPoint:
    """A linearisation of the closed loop (:func:`closed_loop_jacobians`).

    Attributes
    ----------
    A : ndarray (n, n)
        ``dF/dz``, 1/s.
    B : ndarray (n, k)
        ``dF/dc`` for the selected commands.
    z : ndarray (n,)
        The closed-loop state at the point.
    t : float
        Its time, s (the integration step nearest the requested time).
    state_names : tuple of str
        Names of the entries of ``z``.
    input_names : tuple of str
        The commands of ``B``'s columns.
    """

    A: np.ndarray
    B: np.ndarray
    z: np.ndarray
    t: float
    state_names: tuple
    input_names: tuple


def operating_run(source):
    """The :class:`~fahv.sim.run.PreparedRun` behind a result, a saved run or a record file.

    Parameters
    ----------
    source : PreparedRun, SimulationResult, SavedRun, str or Path
        A prepared run; a result (rebuilt from its configuration, as :func:`fahv.load_run`
        does); a saved run; or the path of a ``run.json``.

    Returns
    -------
    PreparedRun
    """
    from pathlib import Path

    from fahv.sim.results import SimulationResult, jsonable
    from fahv.sim.run import PreparedRun, SavedRun, load_run, saved_run_from_record

    if isinstance(source, PreparedRun):
        return source
    if isinstance(source, SimulationResult):
        source = saved_run_from_record(jsonable(source.summary()))
    elif isinstance(source, (str, Path)):
        source = load_run(source)
    if isinstance(source, SavedRun):
        return source.prepare()
    raise ConfigError(f"a run to linearise must be a PreparedRun, SimulationResult, SavedRun or "
                      f"the path of a run.json, got {type(source).__name__}")


def typical_magnitudes(state_names: Sequence[str]) -> np.ndarray:
    """Floor of the difference step of each closed-loop state (its typical magnitude).

    Plant states as :data:`fahv.vehicle.linearise.TYPICAL_MAGNITUDES`; velocities and altitudes
    (V, h and their references, filters, estimates and sensor lags) 1000; their rates 10; angles,
    angular rates, the fuel ratio and everything else 0.1 (modal states 1 and 10).

    Parameters
    ----------
    state_names : sequence of str
        :func:`fahv.sim.run.closed_loop_state_names` of the run.

    Returns
    -------
    ndarray
    """
    from fahv.vehicle.eom import STATE_NAMES

    out = np.full(len(state_names), 0.1)
    for i, name in enumerate(state_names):
        base = name.split()[0]
        if name in STATE_NAMES:
            out[i] = TYPICAL_MAGNITUDES[STATE_NAMES.index(name)]
        elif base.startswith(("V", "h")) and not base.startswith(("Vdot", "hdot")):
            out[i] = 1000.0
        elif base.startswith(("Vdot", "hdot")):
            out[i] = 10.0
    return out


def _check_linearisable(run) -> None:
    if run.profile.flight_computer.mode != "continuous":
        raise ConfigError(
            f"profile {run.profile.name!r}: a sampled flight computer is not a function of the "
            "closed-loop state; linearise with a continuous one (flight_computer.mode = "
            "'continuous')")
    if run.profile.sensors.max_delay_steps(run.scenario.dt):
        raise ConfigError(f"profile {run.profile.name!r}: sensor delays are buffers, not states; "
                          "linearise without them (sensors.*.delay = 0)")


def closed_loop_jacobians(source, t: float = 0.0, *,
                          inputs: Sequence[str] = INPUT_NAMES, eps: float | None = None
                          ) -> ClosedLoopPoint:
    """``A = dF/dz`` and ``B = dF/dc`` of the closed loop at time ``t`` of a run.

    Parameters
    ----------
    source : PreparedRun, SimulationResult, SavedRun, str or Path
        The run (:func:`operating_run`).
    t : float
        Time of the point, s, in [0, duration]; the nearest integration step is used.
    inputs : sequence of str
        Commands among :data:`INPUT_NAMES`.
    eps : float, optional
        Relative difference step (default :data:`fahv.vehicle.linearise.DEFAULT_EPS`).

    Returns
    -------
    ClosedLoopPoint

    Raises
    ------
    ConfigError
        For a time outside the run, an unknown input, a sampled flight computer or sensor
        delays, or a run that stops (leaves the envelope) before ``t``.
    """
    from fahv.sim.run import _rhs_python, _state_at, closed_loop_state_names, weight_names

    run = operating_run(source)
    _check_linearisable(run)
    sc = run.scenario
    if not (isinstance(t, (int, float)) and math.isfinite(t) and 0.0 <= t <= sc.duration):
        raise ConfigError(f"t = {show(t)} s must lie in the run [0, {sc.duration:g}] s")
    inputs = list(inputs)
    bad = [u for u in inputs if u not in INPUT_NAMES]
    if bad or len(set(inputs)) != len(inputs):
        raise ConfigError(f"inputs {inputs!r}: each must be one of {list(INPUT_NAMES)}, none twice")
    n = int(round(t / sc.dt))
    z = run.z0.copy() if n == 0 else _state_at(run, n)
    if not np.all(np.isfinite(z)):
        raise ConfigError(f"the run has no finite state at t = {n * sc.dt:g} s")
    names = list(closed_loop_state_names(run))
    n_named = len(run.controller.state_names)
    w = weight_names(run.controller, z.size - lp.Z_CTRL - n_named)
    if len(w) == z.size - lp.Z_CTRL - n_named:
        names[lp.Z_CTRL + n_named:] = w
    rel = DEFAULT_EPS if eps is None else float(eps)
    steps = rel * np.maximum(np.abs(z), typical_magnitudes(names))
    t_n = n * sc.dt

    def rhs(zz, r=run):
        return _rhs_python(r, t_n, zz, n, None)[0]

    A = np.empty((z.size, z.size))
    for j in range(z.size):
        zp, zm = z.copy(), z.copy()
        zp[j] += steps[j]
        zm[j] -= steps[j]
        A[:, j] = (rhs(zp) - rhs(zm)) / (zp[j] - zm[j])
    B = np.empty((z.size, len(inputs)))
    p_truth, ps, pa, pg, pr, pl, key = run.all_blocks
    for k, name in enumerate(inputs):
        i = _INPUT_INDEX[name]
        h = rel * max(abs(pr[i]), _INPUT_SCALE[name])
        cols = []
        for sign in (1.0, -1.0):
            prs = pr.copy()
            prs[i] += sign * h
            moved = dataclasses.replace(run, blocks=(ps, pa, pg, prs, pl))
            cols.append((rhs(z, moved), prs[i]))
        B[:, k] = (cols[0][0] - cols[1][0]) / (cols[0][1] - cols[1][1])
    return ClosedLoopPoint(A=A, B=B, z=z, t=t_n, state_names=tuple(names),
                           input_names=tuple(inputs))


def linearise_closed_loop(source, t: float = 0.0, *, inputs: Sequence[str] = INPUT_NAMES,
                          outputs: Sequence[str] = ("V", "h"), eps: float | None = None,
                          drop_inactive: bool = True, name: str = "fahv closed loop"):
    """The closed loop (plant, controller, actuators, sensor lags, references) linearised about
    the state of a run at time ``t``, as a python-control ``StateSpace``.

    >>> from fahv.sim import simulate, paper_scenario
    >>> from fahv.sim.linear import linearise_closed_loop
    >>> r = simulate(scenario=paper_scenario(duration=20.0))
    >>> sys = linearise_closed_loop(r, t=15.0)          # inputs V_cmd, h_cmd; outputs V, h
    >>> sys.poles()                                     # the closed-loop eigenvalues there

    Parameters
    ----------
    source : PreparedRun, SimulationResult, SavedRun, str or Path
        The run (a result is rebuilt from its configuration and integrated again up to ``t``).
    t : float
        Time of the point, s (the nearest integration step).
    inputs : sequence of str
        Commands among :data:`INPUT_NAMES` (``V_cmd`` ft/s, ``h_cmd`` ft).
    outputs : sequence of str
        Closed-loop state names (default the true ``V`` and ``h``).
    eps : float, optional
        Relative difference step.
    drop_inactive : bool
        Leave out the states that neither move nor act (zero row and column of ``A``, zero row
        of ``B``): the actuator, sensor-lag and gust states of ideal hardware, which would
        otherwise add eigenvalues at 0.
    name : str
        System name.

    Returns
    -------
    control.StateSpace
        Deviations from the run near ``t``: states named as the closed-loop state (weights
        ``theta_V[i]``, ...), the chosen inputs and outputs, ``D = 0``.

    Raises
    ------
    ConfigError
        As :func:`closed_loop_jacobians`, and for an unknown output name.
    """
    import control

    pt = closed_loop_jacobians(source, t, inputs=inputs, eps=eps)
    outputs = list(outputs)
    bad = [o for o in outputs if o not in pt.state_names]
    if bad or not outputs:
        raise ConfigError(f"outputs {outputs!r}: each must be a closed-loop state name, e.g. "
                          f"{list(pt.state_names[:5])}")
    keep = np.ones(pt.z.size, dtype=bool)
    if drop_inactive:
        keep = (np.any(pt.A != 0.0, axis=1) | np.any(pt.A != 0.0, axis=0)
                | np.any(pt.B != 0.0, axis=1))
        keep[[pt.state_names.index(o) for o in outputs]] = True
    names = [n for n, k in zip(pt.state_names, keep) if k]
    A, B = pt.A[np.ix_(keep, keep)], pt.B[keep]
    C = np.zeros((len(outputs), len(names)))
    for i, o in enumerate(outputs):
        C[i, names.index(o)] = 1.0
    return control.ss(A, B, C, np.zeros((len(outputs), len(pt.input_names))),
                      states=names, inputs=list(pt.input_names), outputs=outputs, name=name)
