"""The adaptive IT2 fuzzy output-feedback controller: model, observer, backstepping, adaptation."""

from fahv.control.settings import ControllerSettings, controller_preset, load_controller

__all__ = ["ControllerSettings", "controller_preset", "load_controller"]
