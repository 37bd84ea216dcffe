"""Vehicle dynamics: parameters, pure equations of motion, trim and linearisation."""

from auv_env.dynamics.analysis import Trim, design_model, linearize, trim
from auv_env.dynamics.params import (
    VEHICLE_PRESETS,
    VehicleParams,
    load_vehicle_file,
    vehicle_params,
)

__all__ = [
    "VEHICLE_PRESETS",
    "VehicleParams",
    "vehicle_params",
    "load_vehicle_file",
    "Trim",
    "trim",
    "linearize",
    "design_model",
]
