"""Synthetic runs: the linear 2-DOF quarter car on a road step, written as a bag.

For examples, tests and benchmarks of the recording and analysis tools without a ROS
graph: the passive car (damping scaled by ``damping_scale``) is simulated exactly
(zero-order-hold discretization) at ``sample_time_s`` and every sample is written as
the plant's PlantMeasurement, the damper force as a ForceCommand and a ControllerStatus
at 10 Hz, with the same message types the nodes publish. Plain Python, no ROS import.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from suspension_control.recording import BagSummary, BagWriter
from suspension_control.recording.cdr import MessageEncoder
from suspension_core.discretize import discretize
from suspension_core.linear_models import passive_loop
from suspension_core.vehicle import VehicleParameters

MEASUREMENT_TOPIC = "/suspension/measurement"
COMMAND_TOPIC = "/suspension/force_command"
STATUS_TOPIC = "/suspension/controller_status"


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


def write_synthetic_bag(path: str | Path, run: SyntheticRun, *, strategy: str = "passive",
                        vehicle: VehicleParameters | None = None, overwrite: bool = False,
                        start_time_ns: int = 1_700_000_000_000_000_000,
                        chunk_size_bytes: int = 1024 * 1024) -> BagSummary:
    """Write ``run`` as a recorded lockstep run (header stamps = simulation time,
    log times = ``start_time_ns`` + simulation time)."""
    v = vehicle or VehicleParameters()
    encoder = MessageEncoder()
    m_type, c_type, s_type = ("suspension_msgs/msg/PlantMeasurement", "suspension_msgs/msg/ForceCommand",
                              "suspension_msgs/msg/ControllerStatus")
    m_proto = encoder.make(m_type, {"header": {"frame_id": "two_dof"}, "wheel_in_contact": True,
                                    "travel_min_m": v.deflection_min_m, "travel_max_m": v.deflection_max_m})
    c_proto = encoder.make(c_type, {"header": {"frame_id": strategy}, "rho": float("nan")})
    s_proto = encoder.make(s_type, {"strategy": strategy, "mode": "lockstep", "rho": float("nan")})
    with BagWriter(path, overwrite=overwrite, flush_interval_s=0, chunk_size_bytes=chunk_size_bytes) as bag:
        for topic, type_name in ((MEASUREMENT_TOPIC, m_type), (COMMAND_TOPIC, c_type), (STATUS_TOPIC, s_type)):
            bag.add_topic(topic, type_name)
        for i, t in enumerate(run.time_s):
            ns = int(round(t * 1e9))
            stamp = replace(m_proto.header.stamp, sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
            m = replace(m_proto, header=replace(m_proto.header, stamp=stamp), sequence=i,
                        deflection_m=float(run.deflection_m[i]),
                        deflection_rate_m_s=float(run.deflection_rate_m_s[i]),
                        sprung_accel_m_s2=float(run.sprung_accel_m_s2[i]),
                        sprung_height_m=float(run.sprung_height_m[i]),
                        unsprung_height_m=float(run.unsprung_height_m[i]),
                        road_height_m=float(run.road_height_m[i]), tire_force_n=float(run.tire_force_n[i]),
                        wheel_in_contact=bool(run.tire_force_n[i] > 0.0),
                        applied_force_n=float(run.force_n[i]))
            bag.write(MEASUREMENT_TOPIC, encoder.serialize(m_type, m), start_time_ns + ns)
            command = replace(c_proto, header=replace(c_proto.header, stamp=stamp), measurement_sequence=i,
                              force_n=float(run.force_n[i]))
            bag.write(COMMAND_TOPIC, encoder.serialize(c_type, command), start_time_ns + ns + 200_000)
            if i % 100 == 0:
                status = replace(s_proto, header=replace(s_proto.header, stamp=stamp),
                                 force_n=float(run.force_n[i]), updates=i + 1)
                bag.write(STATUS_TOPIC, encoder.serialize(s_type, status), start_time_ns + ns + 300_000)
    return bag.summary()

