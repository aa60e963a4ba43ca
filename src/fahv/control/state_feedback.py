"""The paper's design with the true angle of attack and flight-path angle: preset ``state-feedback``.

A comparison baseline (ours, not the paper's; docs/compare.md): the controller of
:mod:`fahv.control.fuzzy_backstepping` with every setting of the ``default`` preset, except that
the virtual controls (35)-(42), the fuzzy premises x_V = x_gamma = x_alpha = [V, alpha],
x_q = [V, alpha, gamma], the model terms of the residual mode and the adaptive laws use the
measured alpha and gamma (sensor channels ``alpha`` and ``gamma``, :data:`fahv.vehicle.sensors.S_ALPHA`,
:data:`~fahv.vehicle.sensors.S_GAMMA`; exact in the shipped realism profiles) instead of the
observer's alpha_hat and gamma_hat (27)-(28). The difference to ``default`` is the cost of the
observer.

The kernel copies the controller state into its scratch, puts the measured angles where the
observer's estimates are, and calls the paper controller's kernel
(:func:`fahv.control.fuzzy_backstepping.fuzzy_backstepping_step`) unchanged; the observer states
are not integrated (their derivatives are set to zero) and the block declares no estimates, so the
loop's observer-error measures are not defined for it.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
from numba import njit

from fahv.control.base import ControllerArrays
from fahv.control.fuzzy_backstepping import (C_ALPHA_HAT, C_GAMMA_HAT, C_THETA, STATE_NAMES,
                                             FuzzyBacksteppingController,
                                             fuzzy_backstepping_step, init_command_filters)
from fahv.control.presets import register_preset
from fahv.control.settings import ControllerSettings
from fahv.vehicle.sensors import S_ALPHA, S_GAMMA

__all__ = ["StateFeedbackController", "state_feedback_step", "state_feedback_settings",
           "SF_STATE_NAMES"]

#: Controller states: those of the paper controller, the observer's two held (not used).
SF_STATE_NAMES = tuple({"gamma_hat": "gamma_hat_unused", "alpha_hat": "alpha_hat_unused"}.get(n, n)
                       for n in STATE_NAMES)


@njit(cache=True)
def state_feedback_step(t, xc, y, r, pc, data, work, u, dxc, diag):
    """The kernel (contract of :mod:`fahv.control.base`): the paper controller's kernel on a copy
    of ``xc`` whose alpha_hat, gamma_hat are the measured alpha, gamma (``work[:len(xc)]``); the
    rest of ``work`` is the paper kernel's scratch."""
    n = xc.shape[0]
    xs = work[:n]
    for i in range(n):
        xs[i] = xc[i]
    xs[C_ALPHA_HAT] = y[S_ALPHA]
    xs[C_GAMMA_HAT] = y[S_GAMMA]
    fuzzy_backstepping_step(t, xs, y, r, pc, data, work[n:], u, dxc, diag)
    # no observer: its states stay where they started
    dxc[C_GAMMA_HAT] = 0.0
    dxc[C_ALPHA_HAT] = 0.0


def state_feedback_settings() -> ControllerSettings:
    """The shipped settings of the ``state-feedback`` preset (``data/presets/state-feedback.toml``:
    the ``default`` preset's values)."""
    ref = resources.files("fahv") / "data" / "presets" / "state-feedback.toml"
    with resources.as_file(ref) as p:
        return ControllerSettings.from_toml(p)


class StateFeedbackController(FuzzyBacksteppingController):
    """The paper's controller fed the true alpha and gamma instead of its observer's estimates.

    Parameters
    ----------
    settings : ControllerSettings
        As for :class:`~fahv.control.fuzzy_backstepping.FuzzyBacksteppingController` (the preset:
        :func:`state_feedback_settings`).
    theta0 : tuple of 4 arrays, optional
        Initial adaptive weights (V, gamma, alpha, q); default drawn from the scenario's seed (the
        same draw as the paper controller with the same settings).
    """

    kernel = state_feedback_step
    state_names = SF_STATE_NAMES
    estimates: dict = {}

    def build(self, vehicle, scenario, envelope, y0, r0, u0) -> ControllerArrays:
        """The paper controller's arrays, with the command filters started from the measured
        alpha and gamma; the scratch is longer by the copy of the state."""
        a = super().build(vehicle, scenario, envelope, y0, r0, u0)
        y0 = np.asarray(y0, float)
        xc = a.x0.copy()
        xc[C_ALPHA_HAT] = y0[S_ALPHA]
        xc[C_GAMMA_HAT] = y0[S_GAMMA]
        init_command_filters(xc, y0, np.asarray(r0, float), a.params, a.data, np.zeros(a.n_work))
        return ControllerArrays(params=a.params, data=a.data, x0=xc, n_work=a.n_work + xc.size)

    def eigenvalues(self) -> list[complex]:
        """Poles of the differentiator and the command filters (no observer pole)."""
        k_o = -self.settings.gains.k_o
        return [p for p in super().eigenvalues() if p != k_o]

    def describe(self) -> dict:
        """The settings as plain data, marked as state feedback."""
        d = super().describe()
        d["controller"] = "state feedback: measured alpha and gamma in place of the observer (ours)"
        return d


register_preset("state-feedback", lambda: StateFeedbackController(state_feedback_settings()))

