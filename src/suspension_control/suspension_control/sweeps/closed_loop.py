"""Plant and controller in one loop without ROS: the 2-DOF backend closed by the runtime.

This module and the Monte Carlo task (:mod:`.monte_carlo`, which builds the roads and the actuator
limits) are the exception to "suspension_control imports nothing of quarter_car_sim"
(docs/architecture.md, rule 3): a sweep runs thousands of closed loops,
and a ROS graph per run would cost more than the run. The plant is the plant node's own
corner (:class:`quarter_car_sim.pacing.Corner`: the actuator, then the 2-DOF backend with its
end stops and tire lift-off); the controller is the runtime the controller node runs
(:class:`~suspension_control.runtime.supervisor.ControllerRuntime` around the strategy
:func:`~suspension_control.runtime.configuration.build_controller` makes), answering every
measurement as in lockstep. The measurement of step k is the plant's state at t_k, with
white Gaussian noise of the given standard deviations on the deflection and the chassis
acceleration (the controllers' inputs; the deflection rate is taken as measured).

The linear-car loop of the semi-active tuning (:func:`suspension_control.design.semi_active.simulate`)
is a different model on purpose: the linear car sampled exactly, for spectra comparable
with the frequency-domain criterion. Plain Python + numpy, no ROS.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from quarter_car_sim.actuator import Actuator, ActuatorLimits
from quarter_car_sim.models.two_dof import TwoDofBackend
from quarter_car_sim.pacing import Corner
from quarter_car_sim.plant import RoadProfile
from suspension_control.analysis.run_data import RunData
from suspension_control.runtime.configuration import ControllerSetup
from suspension_control.runtime.supervisor import ControllerRuntime
from suspension_core.vehicle import VehicleParameters

#: The recorded signals (RunData's measurement fields, analysis.run_data).
_SIGNALS = ("deflection_m", "deflection_rate_m_s", "sprung_accel_m_s2", "sprung_height_m", "unsprung_height_m",
            "road_height_m", "tire_force_n", "applied_force_n")


def simulate_closed_loop(vehicle: VehicleParameters, setup: ControllerSetup, road: RoadProfile, duration_s: float, *,
                         actuator: ActuatorLimits, deflection_noise_m: float = 0.0,
                         accel_noise_m_s2: float = 0.0, seed: int = 0, label: str = "") -> tuple[RunData, int]:
    """Run the car ``vehicle`` on ``road`` for ``duration_s`` under the controller ``setup``.

    Parameters
    ----------
    vehicle : VehicleParameters
        The simulated car (the controller keeps the vehicle it was built with).
    setup : ControllerSetup
        A fresh strategy and the node's settings (:func:`~suspension_control.runtime.configuration.build_controller`).
    road : RoadProfile
    duration_s : float
        Simulated time [s].
    actuator : ActuatorLimits
        The active actuator (bound, lag, fail-safe damping).
    deflection_noise_m, accel_noise_m_s2 : float
        Standard deviations of the measurement noise (0: none).
    seed : int
        Seed of the noise.
    label : str
        The run's label.

    Returns
    -------
    (RunData, int)
        The run as the analysis reads a recorded one (:func:`~suspension_control.analysis.kpis.compute_kpis`
        takes it), and the controller's updates in fail-safe after the start-up.
    """
    dt = setup.settings.sample_time_s
    corner = Corner(TwoDofBackend(vehicle, road, sample_time_s=dt), Actuator(actuator, dt))
    runtime = ControllerRuntime(setup.strategy, setup.settings)
    count = int(round(duration_s / dt)) + 1
    noise = np.random.default_rng(seed).standard_normal((count, 2)) * (deflection_noise_m, accel_noise_m_s2)
    noise_def, noise_acc = noise[:, 0].tolist(), noise[:, 1].tolist()
    record = np.empty((count, len(_SIGNALS)))
    contact = np.empty(count, dtype=bool)
    sample = corner.reset()
    failsafe = 0
    started = False   # the start-up fail-safe (recovery_samples good samples) is not counted
    for k in range(count):
        s = sample.state
        record[k] = (s.deflection_m, s.deflection_rate_m_s, s.sprung_accel_m_s2, s.sprung_height_m,
                     s.unsprung_height_m, s.road_height_m, s.tire_force_n, sample.applied_force_n)
        contact[k] = s.wheel_in_contact
        if k == count - 1:
            break
        force = runtime.step(s.deflection_m + noise_def[k], s.deflection_rate_m_s, s.sprung_accel_m_s2 + noise_acc[k])
        started = started or not runtime.failsafe
        failsafe += started and runtime.failsafe
        sample = corner.advance([force])
    signals = {name: record[:, i] for i, name in enumerate(_SIGNALS)}
    signals["travel_min_m"] = np.full(count, vehicle.deflection_min_m)
    signals["travel_max_m"] = np.full(count, vehicle.deflection_max_m)
    time_s = np.arange(count) * dt
    run = RunData(Path(f"<{label or 'simulation'}>"), label, time_s, np.arange(count), signals, contact,
                  np.zeros(count, dtype=np.int64), strategy=_strategy_name(setup), backend="two_dof")
    return run, failsafe


def _strategy_name(setup: ControllerSetup) -> str:
    strategy: Optional[object] = setup.strategy
    return str(getattr(strategy, "name", type(strategy).__name__))
