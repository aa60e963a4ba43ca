"""fahv: flexible air-breathing hypersonic vehicle simulation and adaptive IT2 fuzzy control.

The names below load on first use, so ``import fahv`` (and ``fahv --help``) does not import numba
or scipy. Importing the package first drops numba caches made from other sources
(:mod:`fahv.compiled_cache`).
"""

from fahv.compiled_cache import purge_stale_caches as _purge_stale_caches

__version__ = "0.1.0"
__all__ = ["VehicleParameters", "default_parameters", "load_parameters", "load_run", "__version__"]

_LAZY = {"VehicleParameters": "fahv.vehicle.parameters",
         "default_parameters": "fahv.vehicle.parameters",
         "load_parameters": "fahv.vehicle.parameters",
         "load_run": "fahv.sim.run"}


_purge_stale_caches()


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fahv' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
