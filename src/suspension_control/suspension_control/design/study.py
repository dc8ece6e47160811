"""Grid studies of the LTI H-infinity design and of Skyhook over the criterion.

Module-level point functions so that the grid can run on several processes (the sweep engine). Plain
Python, no ROS.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from suspension_core.vehicle import VehicleParameters

from .criterion import GridStudy, controller_terms, grid_study, passive_terms
from .lmi import synthesize_lti
from .weights import SensorModel, WeightParameters, generalized_plant, implemented_controller


def lti_point(rho1: float, rho2: float, vehicle: VehicleParameters, weights: WeightParameters,
              gamma_relaxation: float = 0.0, sensors: SensorModel | None = None) -> tuple[np.ndarray, dict]:
    """Synthesize the LTI design at (rho1, rho2) and return its I terms and ``{gamma, ...}``."""
    sensors = SensorModel() if sensors is None else sensors
    result = synthesize_lti(generalized_plant(vehicle, weights, rho1, rho2, sensors=sensors),
                            gamma_relaxation=gamma_relaxation)
    controller = implemented_controller(result.controllers[0], sensors)
    terms = controller_terms(vehicle, controller, vehicle.damping_n_s_m, sensors.inputs)
    return terms, {"gamma": result.gamma, "gamma_optimal": result.gamma_optimal,
                   "gamma_floor": gamma_floor(weights, rho1),
                   "max_controller_pole_rad_s": result.conditioning["max_controller_pole_rad_s"]}


def gamma_floor(weights: WeightParameters, rho1: float) -> float:
    """The lower bound ``W_zs(0) W_zr = zs_gain rho1 road_gain`` of every design's gamma.

    At DC the chassis follows the road (z_s / z_r = 1) whatever the controller, so the
    weighted norm from w1 to W_zs z_s is at least this (docs/design.md, "Where the
    minimal gamma sits").
    """
    return float(weights.zs_gain * rho1 * weights.road_gain)


def lti_grid(vehicle: VehicleParameters, weights: WeightParameters, rho1_values: Sequence[float],
             rho2_values: Sequence[float], gamma_relaxation: float = 0.0, workers: int | None = None,
             progress: bool = True, sensors: SensorModel | None = None, scheduler: str | None = None) -> GridStudy:
    """J_v grid of the LTI H-infinity design over (rho1, rho2) (axis 0 = rho1), on the sweep engine
    (``workers`` embedded processes, or the Dask cluster at ``scheduler``)."""
    return grid_study(lti_point, (vehicle, weights, gamma_relaxation, sensors), ("rho1", "rho2"), rho1_values,
                      rho2_values, passive_terms(vehicle), workers=workers, progress=progress,
                      label="H-infinity grid", scheduler=scheduler)
