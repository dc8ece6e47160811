"""Synthetic runs: the linear 2-DOF quarter car on a road step (passive, or with a semi-active
damper held at one level), and the linear 7-DOF full vehicle on two-track roads or in a
prescribed chassis motion, written as bags.

For examples, tests and benchmarks of the recording and analysis tools without a ROS
graph: the passive car (damping scaled by ``damping_scale``) is simulated exactly
(zero-order-hold discretization) at ``sample_time_s`` and every sample is written as
the plant's PlantMeasurement, the damper force as a ForceCommand and a ControllerStatus
at 10 Hz, with the same message types the nodes publish. A full-vehicle bag has the topics
of the vehicle plant (docs/full-vehicle.md): each corner's under ``/<corner>/`` and the
ChassisState on ``/suspension/chassis_state``, published before the corners of its sample.
Plain Python, no ROS import.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from suspension_control.recording import BagSummary, BagWriter
from suspension_control.recording.cdr import MessageEncoder
from suspension_core.damper import DamperMap
from suspension_core.discretize import discretize
from suspension_core.full_vehicle import CORNERS, FullVehicleParameters, load_full_vehicle, static_corner_loads_n
from suspension_core.linear_models import passive_loop, quarter_car
from suspension_core.paths import resolve_path
from suspension_core.seven_dof import DEFAULT_VEHICLE_FILE, OUTPUT_NAMES, seven_dof
from suspension_core.vehicle import VehicleParameters

MEASUREMENT_TOPIC = "/suspension/measurement"
COMMAND_TOPIC = "/suspension/force_command"
STATUS_TOPIC = "/suspension/controller_status"
CHASSIS_TOPIC = "/suspension/chassis_state"
MEASUREMENT_TYPE, COMMAND_TYPE, STATUS_TYPE, CHASSIS_TYPE = (
    "suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
    "suspension_msgs/msg/ControllerStatus", "suspension_msgs/msg/ChassisState")


@dataclass(frozen=True)
class SyntheticRun:
    """The simulated signals (index k at time k * sample_time_s)."""

    time_s: np.ndarray
    sprung_height_m: np.ndarray
    unsprung_height_m: np.ndarray
    road_height_m: np.ndarray
    deflection_m: np.ndarray
    deflection_rate_m_s: np.ndarray
    sprung_accel_m_s2: np.ndarray
    tire_force_n: np.ndarray
    force_n: np.ndarray
    #: The plant's ``actuator_power_w`` per sample (None: 0, the ideal actuator's) [W].
    actuator_power_w: np.ndarray | None = None
    #: The plant's ``damper_level`` per sample (None: NaN, an active actuator's).
    damper_level: np.ndarray | None = None


def simulate_step(vehicle: VehicleParameters | None = None, *, duration_s: float = 10.0,
                  sample_time_s: float = 0.001, step_time_s: float = 5.0, step_height_m: float = -0.04,
                  damping_scale: float = 1.0) -> SyntheticRun:
    """Simulate the linear passive car (damping ``damping_scale * c``) over a road step.

    The damper is modelled as the actuator force ``u = -damping_scale * c * z_def'`` on an
    undamped suspension, so that ``force_n`` is what an active car would apply.
    """
    v = vehicle or VehicleParameters()
    ms, mus, k, kt = v.sprung_mass_kg, v.unsprung_mass_kg, v.spring_stiffness_n_m, v.tire_stiffness_n_m
    c = damping_scale * v.damping_n_s_m
    # The passive car of docs/method.md Section 1 (state [z_s, z_s', z_us, z_us'], input z_r),
    # sampled exactly for a road height held over each sample.
    sampled = discretize(passive_loop(replace(v, damping_n_s_m=c)), sample_time_s, "zoh")
    ad, bd = sampled.A, sampled.B[:, 0]
    n = int(round(duration_s / sample_time_s)) + 1
    time_s = np.arange(n) * sample_time_s
    road = np.where(time_s >= step_time_s, step_height_m, 0.0)
    x = np.zeros((n, 4))
    for i in range(1, n):
        x[i] = ad @ x[i - 1] + bd * road[i - 1]
    deflection, rate = x[:, 0] - x[:, 2], x[:, 1] - x[:, 3]
    force = -c * rate
    accel = (-k * deflection + force) / ms
    static = (ms + mus) * v.gravity_m_s2
    tire = np.maximum(0.0, static - kt * (x[:, 2] - road))
    return SyntheticRun(time_s, x[:, 0], x[:, 2], road, deflection, rate, accel, tire, force)


def simulate_semi_active_step(damper: DamperMap, level: float, vehicle: VehicleParameters | None = None, *,
                              duration_s: float = 2.0, sample_time_s: float = 0.001, step_time_s: float = 0.5,
                              step_height_m: float = -0.04) -> SyntheticRun:
    """The linear car with the semi-active ``damper`` held at ``level`` in place of its damper, on a road step.

    As the plant steps it (docs/plant.md, "Actuators: ideal, lagged, semi-active"): over the
    step [k, k + 1] the force is the map's ``u(level, v_k)`` at sample k's deflection rate,
    held (zero-order hold of the undamped car's inputs ``[z_r, u]``), and recorded in sample
    k + 1 (sample 0: 0 N) with the level and the valve's ``i^2 R``.
    """
    v = vehicle or VehicleParameters()
    sampled = discretize(quarter_car(v, damping_n_s_m=0.0), sample_time_s, "zoh")
    ad, bd = sampled.A, sampled.B
    n = int(round(duration_s / sample_time_s)) + 1
    time_s = np.arange(n) * sample_time_s
    road = np.where(time_s >= step_time_s, step_height_m, 0.0)
    x = np.zeros((n, 4))
    force = np.zeros(n)
    for i in range(1, n):
        force[i] = damper.force_n(level, float(x[i - 1, 1] - x[i - 1, 3]))
        x[i] = ad @ x[i - 1] + bd @ np.array([road[i - 1], force[i]])
    deflection, rate = x[:, 0] - x[:, 2], x[:, 1] - x[:, 3]
    # The chassis' acceleration at sample k under the force of the step it starts (the plant's).
    next_force = np.append(force[1:], damper.force_n(level, float(rate[-1])))
    accel = (-v.spring_stiffness_n_m * deflection + next_force) / v.sprung_mass_kg
    tire = np.maximum(0.0, (v.sprung_mass_kg + v.unsprung_mass_kg) * v.gravity_m_s2
                      - v.tire_stiffness_n_m * (x[:, 2] - road))
    return SyntheticRun(time_s, x[:, 0], x[:, 2], road, deflection, rate, accel, tire, force,
                        actuator_power_w=np.full(n, damper.coil_power_w(level)), damper_level=np.full(n, level))


class _CornerMessages:
    """The serialized PlantMeasurement, ForceCommand and ControllerStatus of one plant's samples."""

    def __init__(self, encoder: MessageEncoder, run: SyntheticRun, *, strategy: str, frame_id: str,
                 travel_min_m: float, travel_max_m: float) -> None:
        self.encoder, self.run = encoder, run
        self.m_proto = encoder.make(MEASUREMENT_TYPE, {"header": {"frame_id": frame_id}, "wheel_in_contact": True,
                                                       "travel_min_m": travel_min_m, "travel_max_m": travel_max_m})
        self.c_proto = encoder.make(COMMAND_TYPE, {"header": {"frame_id": strategy}, "rho": float("nan")})
        self.s_proto = encoder.make(STATUS_TYPE, {"strategy": strategy, "mode": "lockstep", "rho": float("nan")})

    def stamp(self, ns: int) -> object:
        return replace(self.m_proto.header.stamp, sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def measurement(self, i: int, stamp: object) -> bytes:
        run, proto = self.run, self.m_proto
        m = replace(proto, header=replace(proto.header, stamp=stamp), sequence=i,
                    deflection_m=float(run.deflection_m[i]),
                    deflection_rate_m_s=float(run.deflection_rate_m_s[i]),
                    sprung_accel_m_s2=float(run.sprung_accel_m_s2[i]),
                    sprung_height_m=float(run.sprung_height_m[i]),
                    unsprung_height_m=float(run.unsprung_height_m[i]),
                    road_height_m=float(run.road_height_m[i]), tire_force_n=float(run.tire_force_n[i]),
                    wheel_in_contact=bool(run.tire_force_n[i] > 0.0),
                    applied_force_n=float(run.force_n[i]),
                    actuator_power_w=0.0 if run.actuator_power_w is None else float(run.actuator_power_w[i]),
                    damper_level=math.nan if run.damper_level is None else float(run.damper_level[i]))
        return self.encoder.serialize(MEASUREMENT_TYPE, m)

    def command(self, i: int, stamp: object) -> bytes:
        proto = self.c_proto
        command = replace(proto, header=replace(proto.header, stamp=stamp), measurement_sequence=i,
                          force_n=float(self.run.force_n[i]))
        return self.encoder.serialize(COMMAND_TYPE, command)

    def status(self, i: int, stamp: object) -> bytes:
        proto = self.s_proto
        status = replace(proto, header=replace(proto.header, stamp=stamp), force_n=float(self.run.force_n[i]),
                         updates=i + 1)
        return self.encoder.serialize(STATUS_TYPE, status)


def write_synthetic_bag(path: str | Path, run: SyntheticRun, *, strategy: str = "passive",
                        vehicle: VehicleParameters | None = None, overwrite: bool = False,
                        start_time_ns: int = 1_700_000_000_000_000_000,
                        chunk_size_bytes: int = 1024 * 1024) -> BagSummary:
    """Write ``run`` as a recorded lockstep run (header stamps = simulation time,
    log times = ``start_time_ns`` + simulation time)."""
    v = vehicle or VehicleParameters()
    messages = _CornerMessages(MessageEncoder(), run, strategy=strategy, frame_id="two_dof",
                               travel_min_m=v.deflection_min_m, travel_max_m=v.deflection_max_m)
    with BagWriter(path, overwrite=overwrite, flush_interval_s=0, chunk_size_bytes=chunk_size_bytes) as bag:
        for topic, type_name in ((MEASUREMENT_TOPIC, MEASUREMENT_TYPE), (COMMAND_TOPIC, COMMAND_TYPE),
                                 (STATUS_TOPIC, STATUS_TYPE)):
            bag.add_topic(topic, type_name)
        for i, t in enumerate(run.time_s):
            ns = int(round(t * 1e9))
            stamp = messages.stamp(ns)
            bag.write(MEASUREMENT_TOPIC, messages.measurement(i, stamp), start_time_ns + ns)
            bag.write(COMMAND_TOPIC, messages.command(i, stamp), start_time_ns + ns + 200_000)
            if i % 100 == 0:
                bag.write(STATUS_TOPIC, messages.status(i, stamp), start_time_ns + ns + 300_000)
    return bag.summary()


# -- the full vehicle ---------------------------------------------------------------------------
#: ChassisState's motion fields, in the order of the message.
CHASSIS_SIGNALS = ("heave_m", "pitch_rad", "roll_rad", "heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s",
                   "heave_accel_m_s2", "pitch_accel_rad_s2", "roll_accel_rad_s2", "seat_accel_m_s2")


@dataclass(frozen=True)
class SyntheticFullVehicleRun:
    """A full-vehicle run: the chassis' motion (:data:`CHASSIS_SIGNALS`) and each corner as a quarter car."""

    time_s: np.ndarray
    chassis: dict[str, np.ndarray]
    corners: dict[str, SyntheticRun]
    vehicle: FullVehicleParameters


def default_full_vehicle() -> FullVehicleParameters:
    """The shipped car (``config/vehicle/renault_scenic_full.yaml``)."""
    return load_full_vehicle(resolve_path(DEFAULT_VEHICLE_FILE))


def bump_roads(vehicle: FullVehicleParameters, time_s: np.ndarray, *, speed_m_s: float = 10.0,
               height_m: float = 0.05, length_m: float = 1.0, start_time_s: float = 1.0,
               sides: tuple[str, ...] = ("left", "right")) -> dict[str, np.ndarray]:
    """Road height under each wheel for a cosine bump met by the front wheels at ``start_time_s``.

    The rear wheels meet it ``wheelbase / speed`` later; ``sides`` ``("left",)`` puts it under
    the left wheels only (a roll input).
    """
    roads = {}
    for corner in CORNERS:
        delay = 0.0 if corner.startswith("front") else vehicle.wheelbase_m / speed_m_s
        x = (time_s - start_time_s - delay) * speed_m_s  # distance into the bump [m]
        profile = np.where((x >= 0) & (x <= length_m), 0.5 * height_m * (1 - np.cos(2 * np.pi * x / length_m)), 0.0)
        roads[corner] = profile if corner.split("_")[1] in sides else np.zeros_like(time_s)
    return roads


def simulate_full_vehicle(roads: dict[str, np.ndarray], time_s: np.ndarray,
                          vehicle: FullVehicleParameters | None = None, *,
                          damping_scale: float = 1.0) -> SyntheticFullVehicleRun:
    """The passive linear 7-DOF car (each corner's damping times ``damping_scale``) on ``roads``.

    Simulated exactly for road heights held over each sample (zero-order hold) on the uniform
    ``time_s``; no actuator force (``force_n`` 0). Tire forces are the static loads plus
    ``k_t (z_r - z_w)``, floored at 0.
    """
    car = vehicle or default_full_vehicle()
    car = replace(car, corners=tuple(replace(c, damping_n_s_m=damping_scale * c.damping_n_s_m) for c in car.corners))
    dt = float(time_s[1] - time_s[0])
    model = seven_dof(car)
    sampled = discretize(model, dt, "zoh")
    u = np.zeros((time_s.size, 8))
    for k, corner in enumerate(CORNERS):
        u[:, k] = roads[corner]
    x = np.zeros((time_s.size, model.A.shape[0]))
    ad, bd = sampled.A, sampled.B
    for i in range(1, time_s.size):
        x[i] = ad @ x[i - 1] + bd @ u[i - 1]
    y = x @ model.C.T + u @ model.D.T
    out = {name: y[:, k] for k, name in enumerate(OUTPUT_NAMES)}
    # deflection rates: the deflection rows act on q only, so the same rows on q' give the rates
    rates = x[:, 7:] @ model.C[:4, :7].T
    loads = static_corner_loads_n(car)
    corners = {}
    for k, corner in enumerate(CORNERS):
        corners[corner] = SyntheticRun(
            time_s, out[f"chassis_height_{corner}_m"], out[f"wheel_height_{corner}_m"], roads[corner],
            out[f"deflection_{corner}_m"], rates[:, k], out[f"chassis_accel_{corner}_m_s2"],
            np.maximum(0.0, loads[corner] + out[f"tire_force_change_{corner}_n"]), np.zeros(time_s.size))
    return SyntheticFullVehicleRun(time_s, {name: out[name] for name in CHASSIS_SIGNALS}, corners, car)


def rigid_chassis_motion(heave: tuple[np.ndarray, np.ndarray, np.ndarray], pitch: tuple[np.ndarray, ...],
                         roll: tuple[np.ndarray, ...], time_s: np.ndarray,
                         vehicle: FullVehicleParameters | None = None) -> SyntheticFullVehicleRun:
    """A prescribed chassis motion over wheels held on a flat road.

    ``heave``, ``pitch`` and ``roll`` are each (position, rate, acceleration) arrays on
    ``time_s``. The corners follow the rigid body (chassis above a wheel at ``x`` ahead of and
    ``y`` left of the centre of gravity: ``z - x theta + y phi``), the seat likewise.
    """
    car = vehicle or default_full_vehicle()
    chassis = {}
    for (name, unit), values in zip((("heave", "m"), ("pitch", "rad"), ("roll", "rad")), (heave, pitch, roll)):
        chassis[f"{name}_{unit}"], chassis[f"{name}_rate_{unit}_s"], chassis[f"{name}_accel_{unit}_s2"] = \
            (np.asarray(v, dtype=float) for v in values)

    def point(x: float, y: float, kind: str) -> np.ndarray:
        suffix = {"": ("heave_m", "pitch_rad", "roll_rad"),
                  "rate": ("heave_rate_m_s", "pitch_rate_rad_s", "roll_rate_rad_s"),
                  "accel": ("heave_accel_m_s2", "pitch_accel_rad_s2", "roll_accel_rad_s2")}[kind]
        return chassis[suffix[0]] - x * chassis[suffix[1]] + y * chassis[suffix[2]]

    chassis["seat_accel_m_s2"] = point(*car.seat_position_m(), "accel")
    loads = static_corner_loads_n(car)
    zeros = np.zeros(time_s.size)
    corners = {}
    for corner in CORNERS:
        x, y = car.corner_position_m(corner)
        height = point(x, y, "")
        corners[corner] = SyntheticRun(time_s, height, zeros, zeros, height, point(x, y, "rate"),
                                       point(x, y, "accel"), np.full(time_s.size, loads[corner]), zeros)
    return SyntheticFullVehicleRun(np.asarray(time_s, dtype=float), chassis, corners, car)


def write_full_vehicle_bag(path: str | Path, run: SyntheticFullVehicleRun, *, strategy: str = "passive",
                           overwrite: bool = False, start_time_ns: int = 1_700_000_000_000_000_000,
                           chunk_size_bytes: int = 1024 * 1024) -> BagSummary:
    """Write ``run`` as a recorded lockstep full-vehicle run (the topics of the vehicle plant and
    four corner controllers; header stamps = simulation time)."""
    encoder = MessageEncoder()
    car = run.vehicle
    corners = {c: _CornerMessages(encoder, run.corners[c], strategy=strategy, frame_id="seven_dof",
                                  travel_min_m=car.corner(c).deflection_min_m,
                                  travel_max_m=car.corner(c).deflection_max_m) for c in CORNERS}
    chassis_proto = encoder.make(CHASSIS_TYPE, {"header": {"frame_id": "seven_dof"},
                                                "seat_from_front_axle_m": car.seat_from_front_axle_m,
                                                "seat_left_of_centre_m": car.seat_left_of_centre_m})
    with BagWriter(path, overwrite=overwrite, flush_interval_s=0, chunk_size_bytes=chunk_size_bytes) as bag:
        bag.add_topic(CHASSIS_TOPIC, CHASSIS_TYPE)
        for corner in CORNERS:
            for suffix, type_name in (("measurement", MEASUREMENT_TYPE), ("force_command", COMMAND_TYPE),
                                      ("controller_status", STATUS_TYPE)):
                bag.add_topic(f"/{corner}/suspension/{suffix}", type_name)
        for i, t in enumerate(run.time_s):
            ns = int(round(t * 1e9))
            stamp = corners[CORNERS[0]].stamp(ns)
            chassis = replace(chassis_proto, header=replace(chassis_proto.header, stamp=stamp), sequence=i,
                              **{name: float(run.chassis[name][i]) for name in CHASSIS_SIGNALS})
            bag.write(CHASSIS_TOPIC, encoder.serialize(CHASSIS_TYPE, chassis), start_time_ns + ns)
            for k, corner in enumerate(CORNERS):
                bag.write(f"/{corner}/suspension/measurement", corners[corner].measurement(i, stamp),
                          start_time_ns + ns + 1000 * (k + 1))
            for k, corner in enumerate(CORNERS):
                bag.write(f"/{corner}/suspension/force_command", corners[corner].command(i, stamp),
                          start_time_ns + ns + 200_000 + 1000 * k)
                if i % 100 == 0:
                    bag.write(f"/{corner}/suspension/controller_status", corners[corner].status(i, stamp),
                              start_time_ns + ns + 300_000 + 1000 * k)
    return bag.summary()
