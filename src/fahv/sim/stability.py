"""Step-size check: refuse an RK4 step beyond the stability limit of the fastest mode.

Classical RK4 applied to y' = lambda y multiplies y by R(lambda dt) per step, with
R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24; a decaying mode is integrated stably only where
|R(lambda dt)| <= 1. The modes checked are the plant's open-loop poles at the initial condition's
level trim (bending modes up to about 109 rad/s), the actuator and sensor-lag poles, and the poles of
the controller's own filters (at the sample period for a sampled flight computer, whose state is
advanced by one RK4 step per sample).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from fahv.config import ConfigError

__all__ = ["rk4_amplification", "rk4_step_limit", "check_step_size", "block_modes"]


def rk4_amplification(z: complex) -> float:
    """|R(z)| of classical RK4 for ``z = lambda dt``."""
    return abs(1.0 + z + z * z / 2.0 + z ** 3 / 6.0 + z ** 4 / 24.0)


def rk4_step_limit(lam: complex) -> float:
    """The largest step for which RK4 integrates the decaying mode ``lam`` stably (bisection)."""
    lo, hi = 0.0, 10.0 / abs(lam)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if rk4_amplification(lam * mid) <= 1.0:
            lo = mid
        else:
            hi = mid
    return lo


@lru_cache(maxsize=64)
def _plant_poles(p_bytes: bytes, V: float, h: float) -> tuple[complex, ...]:
    from fahv.vehicle.linearise import open_loop_poles

    p = np.frombuffer(p_bytes, dtype=float)
    return tuple(complex(v) for v in open_loop_poles(p, V, h))


def block_modes(vehicle, x0, profile, block) -> list[tuple[str, complex, bool]]:
    """``(label, eigenvalue, sampled)`` of every mode the step must resolve.

    ``sampled`` marks the controller's filters, integrated at the sample period of a sampled
    flight computer.
    """
    modes: list[tuple[str, complex, bool]] = []
    try:
        poles = _plant_poles(vehicle.to_array().tobytes(), float(x0[0]), float(x0[1]))
    except Exception:  # no trim at the initial condition: fall back to the structural modes
        poles = tuple(complex(-z * w, w * np.sqrt(max(1.0 - z * z, 0.0)))
                      for w, z in zip(vehicle["omega"], vehicle["zeta"]))
    for lam in poles:
        modes.append((f"plant mode {lam.real:.4g}{lam.imag:+.4g}j 1/s", lam, False))
    for lam in profile.actuators.eigenvalues():
        modes.append(("actuator", complex(lam), False))
    for name in ("V", "h", "q", "hdot"):
        tau = getattr(profile.sensors, name).tau
        if tau > 0.0:
            modes.append((f"{name} sensor lag", complex(-1.0 / tau), False))
    for lam in block.eigenvalues():
        modes.append((f"controller filter of {block.name!r}", complex(lam), True))
    return modes


def check_step_size(vehicle, x0, dt, profile, block, pl=None) -> None:
    """Raise :class:`ConfigError` when ``dt`` (or the sample period) is beyond an RK4 limit."""
    fc = profile.flight_computer
    Ts = dt * fc.sample_steps(dt) if fc.mode == "sampled" else dt
    for label, lam, sampled in block_modes(vehicle, x0, profile, block):
        if lam.real >= 0.0:
            continue   # unstable open-loop modes are the controller's job, not the integrator's
        h = Ts if sampled else dt
        if rk4_amplification(lam * h) > 1.0:
            limit = rk4_step_limit(lam)
            what = "sample period 1/rate" if sampled and fc.mode == "sampled" else "dt"
            raise ConfigError(
                f"{what} = {h:g} s is beyond the RK4 stability limit {limit:.4g} s of the "
                f"{label} (eigenvalue {lam.real:.4g}{lam.imag:+.4g}j 1/s, |R(lambda dt)| = "
                f"{rk4_amplification(lam * h):.3g} > 1); use a step of at most {limit:.4g} s")
