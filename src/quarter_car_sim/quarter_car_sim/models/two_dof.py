"""The 2-DOF quarter car as a plant backend (docs/method.md, Section 1).

Sprung mass ``m_s`` on a spring ``F_k(z_def)`` and the actuator ``u`` to the unsprung
mass ``m_us``, which rides on a tire spring ``k_t`` to the road. The tire is a contact
point: it pushes but never pulls, so the wheel leaves the road when the tire force
``(m_s + m_us) g - k_t (z_us - z_r)`` would go negative (on the reference -4 cm step
of the passive car it does, for about 27 ms; ``tire_lift_off=False`` gives the linear
tire instead). Hard end stops (a stiff, damped, one-sided spring) act beyond the travel
bounds. By default the plant is the
*active* car (the actuator replaces the damper: the controller's force includes any
damping); ``passive_damper=True`` adds the damper ``F_c`` in parallel. A ``payload``
(:class:`suspension_core.payload.Payload`) adds its weight as a force on the sprung mass.

``F_k`` and ``F_c`` are linear (``k``, ``c`` of the vehicle) or nonlinear tables
(``tables`` with ``spring_force_n(deflection_m)`` and ``damper_force_n(rate_m_s)``,
see ``suspension_core.tables``), taken relative to the static position (the static
preload carries the sprung weight).

Integration: classical RK4 with ``substeps`` per 1 ms sample (default 4, 0.25 ms),
on plain floats (the cost is per step, not per vector). The road (and the payload
force) is evaluated at the RK4 stage times, with the last stage just before the sample's
end, so that an ideal road step at a sample boundary acts from exactly that sample on.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable

from quarter_car_sim.plant import DEFAULT_SAMPLE_TIME_S, PlantState, RoadProfile
from suspension_core.payload import Payload
from suspension_core.tables import load_suspension_tables, scalar_curve
from suspension_core.vehicle import VehicleParameters


def _curve(tables: Any, x_name: str, f_name: str, method: str) -> Callable[[float], float]:
    """A plain-float curve from the tables' points when it exposes them, else its method.

    The backend evaluates the curves at every RK4 stage: numpy's per-call overhead
    would dominate the step (:func:`suspension_core.tables.scalar_curve`).
    """
    if hasattr(tables, x_name) and hasattr(tables, f_name):
        return scalar_curve(getattr(tables, x_name), getattr(tables, f_name))
    return lambda x: float(getattr(tables, method)(x))


class TwoDofBackend:
    """2-DOF quarter-car plant backend (see the module docstring).

    Parameters
    ----------
    vehicle : VehicleParameters
        The car.
    road : RoadProfile
        Road under the tire.
    sample_time_s : float
        Sample period [s].
    tables : object, str, Path or None
        Nonlinear spring/damper tables (an object or a table file path); None: linear.
    substeps : int
        RK4 substeps per sample.
    passive_damper : bool
        Add the damper ``F_c`` in parallel with the actuator (the passive car).
    tire_lift_off : bool
        The tire can leave the road (True, physical). False gives the linear tire of the
        synthesis model, which also pulls (for comparisons with linear theory).
    end_stop_stiffness_n_m, end_stop_damping_n_s_m : float
        The one-sided end-stop spring and damper beyond the travel bounds.
    payload : Payload or None
        Weight put on the sprung mass during the run (None: none).
    """

    name = "two_dof"

    def __init__(self, vehicle: VehicleParameters, road: RoadProfile, *, sample_time_s: float = DEFAULT_SAMPLE_TIME_S,
                 tables: Any = None, substeps: int = 4, passive_damper: bool = False,
                 end_stop_stiffness_n_m: float = 1.0e7, end_stop_damping_n_s_m: float = 1.0e4,
                 tire_lift_off: bool = True, payload: Payload | None = None) -> None:
        if not (math.isfinite(sample_time_s) and sample_time_s > 0.0):
            raise ValueError(f"sample_time_s must be > 0, got {sample_time_s}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps}")
        if not end_stop_stiffness_n_m > 0.0 or not end_stop_damping_n_s_m >= 0.0:
            raise ValueError("end_stop_stiffness_n_m must be > 0 and end_stop_damping_n_s_m >= 0")
        if isinstance(tables, (str, Path)):
            tables = load_suspension_tables(tables)
        self.vehicle = vehicle
        self.road = road
        self.sample_time_s = float(sample_time_s)
        self.substeps = int(substeps)
        self.tables = tables
        self.passive_damper = bool(passive_damper)
        self.travel_min_m = vehicle.deflection_min_m
        self.travel_max_m = vehicle.deflection_max_m
        self._ms = vehicle.sprung_mass_kg
        self._mus = vehicle.unsprung_mass_kg
        self._k = vehicle.spring_stiffness_n_m
        self._c = vehicle.damping_n_s_m if self.passive_damper else 0.0
        self._kt = vehicle.tire_stiffness_n_m
        self._static_tire_n = (vehicle.sprung_mass_kg + vehicle.unsprung_mass_kg) * vehicle.gravity_m_s2
        self._k_stop = float(end_stop_stiffness_n_m)
        self._c_stop = float(end_stop_damping_n_s_m)
        if tables is not None:
            self._spring = _curve(tables, "spring_deflection_m", "spring_force_table_n", "spring_force_n")
            self._damper = _curve(tables, "damper_rate_m_s", "damper_force_table_n", "damper_force_n")
            self._spring_offset_n = self._spring(0.0)
            self._damper_offset_n = self._damper(0.0)
        self.tire_lift_off = bool(tire_lift_off)
        self.payload = payload
        self._gravity = vehicle.gravity_m_s2
        self._k_index = 0
        self._x = (0.0, 0.0, 0.0, 0.0)

    # -- forces -------------------------------------------------------------------------

    def _suspension_force_n(self, z_def: float, v_def: float) -> float:
        """Spring + damper + end-stop force on the chassis, upward, without the actuator."""
        if self.tables is None:
            force = -self._k * z_def - self._c * v_def
        else:
            force = -(self._spring(z_def) - self._spring_offset_n)
            if self.passive_damper:
                force -= self._damper(v_def) - self._damper_offset_n
        if z_def < self.travel_min_m:
            force += max(0.0, -self._k_stop * (z_def - self.travel_min_m) - self._c_stop * v_def)
        elif z_def > self.travel_max_m:
            force += min(0.0, -self._k_stop * (z_def - self.travel_max_m) - self._c_stop * v_def)
        return force

    def _tire_force_n(self, z_us: float, z_r: float) -> float:
        tire = self._static_tire_n - self._kt * (z_us - z_r)
        return tire if tire > 0.0 or not self.tire_lift_off else 0.0

    def _payload_force_n(self, time_s: float) -> float:
        return 0.0 if self.payload is None else self.payload.force_n(time_s, self._gravity)

    def _accelerations(self, zs: float, vs: float, zu: float, vu: float, zr: float, u: float,
                       load: float) -> tuple[float, float]:
        """Accelerations of z_s and z_us; ``load`` is the payload force on the chassis (upward)."""
        f = self._suspension_force_n(zs - zu, vs - vu) + u
        return (f + load) / self._ms, (-f + self._tire_force_n(zu, zr) - self._static_tire_n) / self._mus

    # -- backend interface --------------------------------------------------------------

    def _state(self, force_n: float) -> PlantState:
        zs, vs, zu, vu = self._x
        t = self._k_index * self.sample_time_s
        zr = self.road.height_m(t)
        a_s, _ = self._accelerations(zs, vs, zu, vu, zr, force_n, self._payload_force_n(t))
        z_def = zs - zu
        tire = self._tire_force_n(zu, zr)
        return PlantState(time_s=t, deflection_m=z_def, deflection_rate_m_s=vs - vu, sprung_accel_m_s2=a_s,
                          sprung_height_m=zs, unsprung_height_m=zu, road_height_m=zr, tire_force_n=tire,
                          wheel_in_contact=tire > 0.0 or not self.tire_lift_off,
                          at_end_stop=z_def <= self.travel_min_m or z_def >= self.travel_max_m)

    def reset(self) -> PlantState:
        """Static equilibrium at t = 0 on the road's initial height."""
        self._k_index = 0
        z0 = float(self.road.height_m(0.0))
        self._x = (z0, 0.0, z0, 0.0)
        return self._state(0.0)

    def step(self, force_n: float) -> PlantState:
        """Advance one sample with ``force_n`` held over it; return the state at its end."""
        u = float(force_n)
        h = self.sample_time_s / self.substeps
        t_start = self._k_index * self.sample_time_s
        # The last RK4 stage looks at the road just before the stage time (see module doc).
        end_offset = h * (1.0 - 1e-6)
        height = self.road.height_m
        load = self._payload_force_n
        acc = self._accelerations
        zs, vs, zu, vu = self._x
        p0 = p_mid = p1 = 0.0
        for j in range(self.substeps):
            t0 = t_start + j * h
            zr0, zr_mid, zr1 = height(t0), height(t0 + 0.5 * h), height(t0 + end_offset)
            if self.payload is not None:
                p0, p_mid, p1 = load(t0), load(t0 + 0.5 * h), load(t0 + end_offset)
            a1s, a1u = acc(zs, vs, zu, vu, zr0, u, p0)
            hh = 0.5 * h
            zs2, vs2, zu2, vu2 = zs + hh * vs, vs + hh * a1s, zu + hh * vu, vu + hh * a1u
            a2s, a2u = acc(zs2, vs2, zu2, vu2, zr_mid, u, p_mid)
            zs3, vs3, zu3, vu3 = zs + hh * vs2, vs + hh * a2s, zu + hh * vu2, vu + hh * a2u
            a3s, a3u = acc(zs3, vs3, zu3, vu3, zr_mid, u, p_mid)
            zs4, vs4, zu4, vu4 = zs + h * vs3, vs + h * a3s, zu + h * vu3, vu + h * a3u
            a4s, a4u = acc(zs4, vs4, zu4, vu4, zr1, u, p1)
            w = h / 6.0
            zs, vs, zu, vu = (zs + w * (vs + 2.0 * vs2 + 2.0 * vs3 + vs4),
                              vs + w * (a1s + 2.0 * a2s + 2.0 * a3s + a4s),
                              zu + w * (vu + 2.0 * vu2 + 2.0 * vu3 + vu4),
                              vu + w * (a1u + 2.0 * a2u + 2.0 * a3u + a4u))
        self._x = (zs, vs, zu, vu)
        self._k_index += 1
        return self._state(u)
