"""The controller contract: what a flight-computer block receives, returns and declares.

A controller is a compiled kernel plus a small Python description. The kernel has the signature ::

    step(t, xc, y, r, pc, data, work, u, dxc, diag)

=========  ==================================================================================
``t``      time, s
``xc``     the controller's own state (read only), ``len(state_names)``
``y``      measurements ``[V, h, q, hdot]`` (ft/s, ft, rad/s, ft/s) from the sensor block; ``hdot``
           is an inertial vertical-velocity channel a controller may ignore
``r``      references ``[V_d, Vdot_d, Vddot_d, h_d, hdot_d, hddot_d]`` from the reference block
``pc``     the controller's float parameters
``data``   a tuple of arrays the controller needs (fuzzy premises, gain tables, ...), opaque to the
           loop
``work``   caller-owned scratch of length ``n_work`` (no allocation in the kernel)
``u``      output: commands ``[phi_cmd, delta_e_cmd]`` (fuel equivalence ratio, elevator rad)
``dxc``    output: ``xc'``, the controller state derivative
``diag``   output: the controller's diagnostics ``diag_names``, written only when
           ``diag.shape[0] > 0`` (it is empty at the intermediate Runge-Kutta stages)
=========  ==================================================================================

The controller never sees the plant state: the truth angle of attack and flight-path angle are
used only by the loop's diagnostics (observer errors, from the states named in ``estimates``). A
continuous flight computer integrates ``xc`` with the plant; a sampled one calls ``step`` at its
sample times with held measurements and advances ``xc`` by one Runge-Kutta step of the sample
period (:mod:`fahv.sim.loop`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

__all__ = ["ControllerBlock", "ControllerArrays"]


@dataclasses.dataclass(frozen=True)
class ControllerArrays:
    """What :meth:`ControllerBlock.build` returns for one run.

    Attributes
    ----------
    params : ndarray
        The kernel's float parameters ``pc``.
    data : tuple of ndarray
        The kernel's ``data`` argument.
    x0 : ndarray
        Initial controller state.
    n_work : int
        Scratch length the kernel needs.
    """

    params: np.ndarray
    data: tuple
    x0: np.ndarray
    n_work: int


class ControllerBlock:
    """Base class of a pluggable controller (flight-computer block).

    Subclasses set the class attributes and implement :meth:`build`; see
    ``examples/custom_linear_controller.py`` for a complete user-defined controller.

    Attributes
    ----------
    name : str
        Name shown in reports.
    kernel : numba dispatcher
        The compiled ``step`` function (module docstring for its signature).
    state_names : tuple of str
        Names of the controller states (the columns of the stored time histories).
    diag_names : tuple of str
        Names of the diagnostics the kernel writes.
    estimates : dict
        ``{"alpha_hat": i, "gamma_hat": j}``: indices in ``xc`` of the controller's estimates of
        the angle of attack and flight-path angle, where it has them (for the observer-error
        measures).
    stored_states : int or None
        How many leading controller states to store in the time histories (None: all).
    """

    name: str = "controller"
    kernel: Any = None
    state_names: tuple[str, ...] = ()
    diag_names: tuple[str, ...] = ()
    estimates: dict = {}
    stored_states: int | None = None

    def build(self, vehicle, scenario, envelope, y0: np.ndarray, r0: np.ndarray,
              u0: np.ndarray) -> ControllerArrays:
        """The arrays of one run.

        Parameters
        ----------
        vehicle : VehicleParameters
            The nominal parameter set (the controller never sees the truth model).
        scenario : Scenario
            The run's scenario (seed, initial state, commands).
        envelope : Envelope
            Flight envelope and actuator limits.
        y0 : ndarray (4,)
            Measurements at t = 0.
        r0 : ndarray (6,)
            References at t = 0.
        u0 : ndarray (2,)
            Trim inputs ``[phi, delta_e]`` at the initial state (the actuators start there).

        Returns
        -------
        ControllerArrays
        """
        raise NotImplementedError

    def for_profile(self, profile) -> "ControllerBlock":
        """The block as designed for a realism profile's sensor specification.

        A flight computer's filters are tuned to its sensors' datasheet, not to their
        measurements: a block whose design depends on it returns a copy for ``profile``. It still
        sees only its measurements. The default returns the block itself.

        Parameters
        ----------
        profile : RealismProfile
            The run's profile, its overrides applied.

        Returns
        -------
        ControllerBlock
        """
        return self

    def eigenvalues(self) -> list[complex]:
        """Eigenvalues (1/s) of the controller's own linear filters, for the step-size check."""
        return []

    def describe(self) -> dict:
        """The controller's configuration as plain data (stored in every run record)."""
        return {"name": self.name, "class": type(self).__name__}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"
