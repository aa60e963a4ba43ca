"""fahv: flexible air-breathing hypersonic vehicle simulation and adaptive IT2 fuzzy control."""

from fahv.vehicle.parameters import VehicleParameters, default_parameters, load_parameters

__version__ = "0.1.0"
__all__ = ["VehicleParameters", "default_parameters", "load_parameters", "__version__"]
