"""Named controllers: the shipped presets of every controller block, by name.

The presets of the paper's controller (``default``, ``full-scaled``, ``paper``,
``nominal-backstepping``, ``type1``) are settings files of
:class:`fahv.control.settings.ControllerSettings`; other controller blocks register a factory here
under their own names, so that ``--controller NAME`` and ``simulate(controller=NAME)`` find them:
``robust`` (:mod:`fahv.control.robust`), ``state-feedback`` (:mod:`fahv.control.state_feedback`)
and ``lqr-scheduled`` (:mod:`fahv.control.lqr`).
"""

from __future__ import annotations

from typing import Callable

__all__ = ["register_preset", "block_preset", "block_preset_names"]

_FACTORIES: dict[str, Callable[[], object]] = {}


def register_preset(name: str, factory: Callable[[], object]) -> None:
    """Register a controller block factory under a preset name (no-argument callable)."""
    _FACTORIES[name] = factory


def block_preset(name: str):
    """A new controller block of a registered preset, or None when the name is not registered."""
    _load_builtin()
    factory = _FACTORIES.get(name)
    return factory() if factory is not None else None


def block_preset_names() -> tuple[str, ...]:
    """Names of the registered controller-block presets."""
    _load_builtin()
    return tuple(sorted(_FACTORIES))


def _load_builtin() -> None:
    """Import the modules that register the shipped block presets: ``robust``
    (:mod:`fahv.control.robust`), ``state-feedback`` (:mod:`fahv.control.state_feedback`) and
    ``lqr-scheduled`` (:mod:`fahv.control.lqr`), all ours."""
    import fahv.control.lqr  # noqa: F401  (registers "lqr-scheduled")
    import fahv.control.robust  # noqa: F401  (registers "robust")
    import fahv.control.state_feedback  # noqa: F401  (registers "state-feedback")
