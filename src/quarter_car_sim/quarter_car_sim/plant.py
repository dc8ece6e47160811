"""The plant backend contract: one quarter-car simulation stepped 1 ms at a time.

Every backend (the 2-DOF model in :mod:`quarter_car_sim.models.two_dof`, the MuJoCo
multi-body model in :mod:`quarter_car_sim.models.mujoco_backend`) implements :class:`PlantBackend` and is built
with :func:`make_backend`. The plant node only talks to this interface. Plain Python,
no ROS.

Conventions: SI units, z positive upward, every height and the deflection measured from
the static equilibrium under gravity (all zero at rest on a road at height 0). The
deflection is ``z_def = z_s - z_us`` (negative = compression). The actuator force acts
between chassis and wheel, positive pushes the chassis up and the wheel down.

Writing a backend
-----------------
A backend class is constructed as ``Backend(vehicle, road, **options)`` with

``vehicle`` : :class:`suspension_core.vehicle.VehicleParameters`
``road`` : a :class:`RoadProfile` (see :mod:`quarter_car_sim.roads`)
``options`` : keyword options; every backend accepts ``sample_time_s`` (default
    :data:`DEFAULT_SAMPLE_TIME_S`) and ``tables`` (``None`` for the linear spring and
    damper, or an object with ``spring_force_n(deflection_m)`` and
    ``damper_force_n(rate_m_s)``, as returned by
    ``suspension_core.tables.load_suspension_tables``) and ``payload`` (``None``, or a
    :class:`suspension_core.payload.Payload` whose ``force_n(t, g)`` acts on the chassis:
    included in ``sprung_accel_m_s2``, heights still from the unloaded equilibrium),
    and rejects unknown options with a :class:`TypeError` or :class:`ValueError`.

and registered in :data:`BACKEND_CLASSES` as ``"module:Class"`` so that it is imported
only when asked for (the 2-DOF path never imports mujoco).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from suspension_core.vehicle import VehicleParameters

#: Publishing period of every backend [s]; backends may substep internally.
DEFAULT_SAMPLE_TIME_S = 1e-3

#: Backend name -> "module:Class", imported lazily by :func:`make_backend`.
BACKEND_CLASSES: dict[str, str] = {
    "two_dof": "quarter_car_sim.models.two_dof:TwoDofBackend",
    "mujoco": "quarter_car_sim.models.mujoco_backend:MujocoBackend",
}


@dataclass(frozen=True)
class PlantState:
    """One sample of the plant, relative to static equilibrium under gravity (SI, z up).

    Attributes
    ----------
    time_s : float
        Simulation time of the sample.
    deflection_m, deflection_rate_m_s : float
        Suspension deflection ``z_def = z_s - z_us`` and its rate.
    sprung_accel_m_s2 : float
        Chassis vertical acceleration (gravity removed), at the end of the step, under
        the force applied over the step.
    sprung_height_m, unsprung_height_m, road_height_m : float
        z_s, z_us (wheel centre) and z_r under the tire.
    tire_force_n : float
        Tire normal force on the road (>= 0; ``(m_s + m_us) g`` at rest).
    wheel_in_contact : bool
        True while the tire touches the road.
    at_end_stop : bool
        True while the deflection is on (or beyond) a travel bound.
    """

    time_s: float
    deflection_m: float
    deflection_rate_m_s: float
    sprung_accel_m_s2: float
    sprung_height_m: float
    unsprung_height_m: float
    road_height_m: float
    tire_force_n: float
    wheel_in_contact: bool
    at_end_stop: bool


@runtime_checkable
class RoadProfile(Protocol):
    """Road height under the tire as a function of simulation time."""

    def height_m(self, time_s: float) -> float:
        """Road height z_r at ``time_s`` [m]."""
        ...

    def velocity_m_s(self, time_s: float) -> float:
        """Vertical road velocity dz_r/dt at ``time_s`` [m/s] (0 where not differentiable)."""
        ...


@runtime_checkable
class PlantBackend(Protocol):
    """A quarter-car simulation advanced one sample at a time.

    Attributes
    ----------
    name : str
        ``"two_dof"`` or ``"mujoco"``.
    sample_time_s : float
        Publishing period (1 ms); internal substeps are allowed.
    travel_min_m, travel_max_m : float
        Deflection from the static position to each end stop (min < 0 < max).
    """

    name: str
    sample_time_s: float
    travel_min_m: float
    travel_max_m: float

    def reset(self) -> PlantState:
        """Go to static equilibrium at t = 0 on the road's initial height; return that state."""
        ...

    def step(self, force_n: float) -> PlantState:
        """Advance one sample under the actuator force ``force_n`` (already limited)."""
        ...


def make_backend(name: str, vehicle: VehicleParameters, road: RoadProfile, **options: Any) -> PlantBackend:
    """Build the plant backend ``name`` (a key of :data:`BACKEND_CLASSES`).

    Parameters
    ----------
    name : str
        ``"two_dof"`` or ``"mujoco"``.
    vehicle : VehicleParameters
        The car.
    road : RoadProfile
        The road under the tire.
    **options
        Backend options (``sample_time_s``, ``tables``, ``payload``, backend-specific ones).

    Returns
    -------
    PlantBackend
        The backend, not yet reset (call :meth:`PlantBackend.reset` first).

    Raises
    ------
    ValueError
        Unknown backend name.
    ImportError
        The backend's module (or its dependencies, e.g. mujoco) cannot be imported.
    """
    try:
        target = BACKEND_CLASSES[name]
    except KeyError:
        raise ValueError(f"unknown plant backend {name!r} (known: {', '.join(sorted(BACKEND_CLASSES))})") from None
    module_name, class_name = target.split(":")
    module = importlib.import_module(module_name)
    backend_class = getattr(module, class_name)
    return backend_class(vehicle, road, **options)
