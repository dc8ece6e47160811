"""The full vehicle's plant node: the MuJoCo full vehicle, one controller per corner.

``ros2 run quarter_car_sim vehicle_plant_node --ros-args --params-file config/nodes/plant/vehicle_mujoco.yaml``

Steps :class:`~quarter_car_sim.models.full_vehicle_backend.FullVehicleBackend` (a chassis that
heaves, pitches and rolls on four double-wishbone corners) on a two-track scenario
(:mod:`quarter_car_sim.two_track`), and publishes every 1 ms of simulation time:

- one ``PlantMeasurement`` per corner on ``<corner namespace>/<measurement_topic>``
  (``/front_left/suspension/measurement``, ...): the quarter car's message, the corner's
  wheel travel and the chassis point above that wheel;
- one ``ChassisState`` on ``chassis_topic`` (heave, pitch, roll, their rates and
  accelerations, the seat's vertical acceleration), first, with the same sequence and stamp;
- ``/clock`` while subscribed.

It takes one ``ForceCommand`` per corner on ``<corner namespace>/<command_topic>``: the
controller node, unmodified, started once per corner with ``-r __ns:=/front_left`` and its
corner's params file. The protocol (lockstep: every step waits for the four answers; real
time: a watchdog per corner) is :mod:`quarter_car_sim.pacing`, the graph around it
(startup wait, the recorder window, another graph on the domain, the summary line, the exit
codes) :class:`~quarter_car_sim.nodes.plant_graph.PlantGraph`, as for the quarter car. At
start, a controller publishing commands on a topic that is no corner's (a namespace other
than ``corner_namespaces``) ends the run in one line naming the corner and the topics.
Usage: docs/full-vehicle.md.
"""
from __future__ import annotations

import sys
from typing import Any

from quarter_car_sim.actuator import make_actuator
from quarter_car_sim.nodes.plant_graph import (CLOCK_TOPIC_PARAMETER, PACING_PARAMETERS, PlantGraph, RunFailure,
                                               actuator_file_parameter, path_parameter, run)
from quarter_car_sim.pacing import VehicleCorners, VehicleSample
from quarter_car_sim.two_track import load_two_track_scenario
from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import (CORNERS, DEFAULT_CORNER_NAMESPACES, corner_namespaces_problem, corner_topic,
                                          load_full_vehicle)
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable
from suspension_msgs.msg import ChassisState, PlantMeasurement
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table
from suspension_ros.qos import SAMPLE_QOS
from suspension_ros.wire import ENCAPSULATION, message_struct

PROGRAM = "vehicle_plant_node"
FORCE_COMMAND_TYPE = "suspension_msgs/msg/ForceCommand"

#: The vehicle plant node's parameters: declared, checked and documented from here.
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("vehicle_file", "config/vehicle/renault_scenic_full.yaml",
                  "Full-vehicle YAML file (relative: cwd, then $SUSPENSION_ROOT)", runtime=False),
    ParameterSpec("scenario_file", "config/scenarios/full_vehicle/speed_bump_10ms.yaml",
                  "Two-track scenario YAML file: roads of both tracks, speed, duration", runtime=False),
    ParameterSpec("anti_roll_bars", True, "Couple each axle's left and right travel by the vehicle's anti-roll bars",
                  runtime=False),
    ParameterSpec("corner_namespaces", list(DEFAULT_CORNER_NAMESPACES),
                  "Namespace of each corner's topics and controller, in the order front_left, front_right, "
                  "rear_left, rear_right; each ends in its corner's name", runtime=False),
    ParameterSpec("measurement_topic", "suspension/measurement",
                  "PlantMeasurement topic of a corner, relative to its namespace", runtime=False),
    ParameterSpec("command_topic", "suspension/force_command",
                  "ForceCommand topic of a corner, relative to its namespace", runtime=False),
    ParameterSpec("chassis_topic", "/suspension/chassis_state", "ChassisState topic", runtime=False),
    ParameterSpec("wait_for_chassis_subscribers", 1, "Matched subscriptions to wait for on the chassis topic (the "
                  "recorder; 2 with a controller that reads it)", 0, 100, runtime=False),
    ParameterSpec("geometry_file", "config/vehicle/mujoco_geometry.yaml",
                  "Suspension geometry YAML of the four corners (double wishbones, strut, tire)", runtime=False),
    # wait_for_subscribers: on each corner's measurement topic (and a command publisher on each corner's).
    *PACING_PARAMETERS,
    CLOCK_TOPIC_PARAMETER,
))


def _check_namespaces(p: dict[str, Any]) -> list[str]:
    """The corner namespaces and relative corner topics, checked; ParameterError naming the parameter."""
    namespaces = list(p["corner_namespaces"])
    problem = corner_namespaces_problem(namespaces)
    if problem:
        raise ParameterError("corner_namespaces", problem, PROGRAM)
    for name in ("measurement_topic", "command_topic"):
        if p[name].startswith("/"):
            raise ParameterError(name, f"expected a topic relative to the corner namespaces, got {p[name]!r}",
                                 PROGRAM)
    return namespaces


class VehiclePlantNode(PlantGraph):
    """The full vehicle's plant node (see the module docstring). ParameterError or ConfigError when set up wrong."""

    def __init__(self, executor: Any = None, **kwargs: Any) -> None:
        super().__init__(PROGRAM, executor, **kwargs)
        p = declare_table(self, PARAMETERS)
        self._check_common(p, ["measurement_topic", "command_topic", "chassis_topic", "clock_topic"])
        namespaces = _check_namespaces(p)
        self.vehicle = load_full_vehicle(path_parameter(p, "vehicle_file", PROGRAM))
        self.scenario = load_two_track_scenario(path_parameter(p, "scenario_file", PROGRAM))
        from quarter_car_sim.models.full_vehicle_backend import FullVehicleBackend  # mujoco: only when built
        try:
            self.backend = FullVehicleBackend(self.vehicle, self.scenario.wheel_roads(self.vehicle.wheelbase_m),
                                              anti_roll_bars=bool(p["anti_roll_bars"]),
                                              geometry_file=path_parameter(p, "geometry_file", PROGRAM))
        except ConfigError:
            raise
        except ValueError as exc:
            # What the vehicle's corners cannot be built into: the geometry (its linkage, its MuJoCo step).
            raise ParameterError("geometry_file", f"cannot build the full vehicle's corners: {exc}", PROGRAM) from None
        settings = self._timing(p, self.backend.sample_time_s, self.scenario.duration_s)
        actuator_file = actuator_file_parameter(p, PROGRAM)   # the same actuator at every corner
        self.actuators = [make_actuator(actuator_file, self.dt_s, failsafe_damping_n_s_m=corner.damping_n_s_m,
                                        resume_ramp_time_s=p["resume_ramp_time_s"], force_bound_n=p["force_bound_n"],
                                        bandwidth_hz=p["actuator_bandwidth_hz"])
                          for corner in self.vehicle.corners]
        self.wait_for_chassis_subscribers = int(p["wait_for_chassis_subscribers"])
        self.corner_namespaces = namespaces
        self._chassis_pub = self.create_publisher(ChassisState, p["chassis_topic"], SAMPLE_QOS)
        self._corner_pubs = [self.create_publisher(PlantMeasurement, corner_topic(ns, p["measurement_topic"]),
                                                   SAMPLE_QOS) for ns in namespaces]
        frame_id = self.backend.name.encode("utf-8")
        self._frame_id, self._frame_id_length = frame_id, len(frame_id) + 1
        self._pack_measurement = message_struct(PlantMeasurement, {"header.frame_id": len(frame_id)})[0].pack
        self._pack_chassis = message_struct(ChassisState, {"header.frame_id": len(frame_id)})[0].pack
        self._travel_m = [(c.deflection_min_m, c.deflection_max_m) for c in self.vehicle.corners]
        self._seat_m = (self.vehicle.seat_from_front_axle_m, self.vehicle.seat_left_of_centre_m)
        self._connect(p, PARAMETERS, settings, VehicleCorners(self.backend, self.actuators, CORNERS),
                      [self._chassis_pub, *self._corner_pubs],
                      [corner_topic(ns, p["command_topic"]) for ns in namespaces], waited_pubs=self._corner_pubs)

    # -- the ports of the pacer ------------------------------------------------------------------

    def publish(self, k: int, sample: VehicleSample) -> None:
        """Publish sample ``k``: the chassis state, the four corners' measurements, the clock (when subscribed)."""
        sec, nanosec = divmod(k * self.dt_ns, 1_000_000_000)
        if self._clock_subscribed:
            self._publish_clock(sec, nanosec)
        state = sample.state
        frame_id, frame_id_length = self._frame_id, self._frame_id_length
        self._chassis_pub.publish(self._pack_chassis(
            ENCAPSULATION, sec, nanosec, frame_id_length, frame_id, k, state.heave_m, state.pitch_rad, state.roll_rad,
            state.heave_rate_m_s, state.pitch_rate_rad_s, state.roll_rate_rad_s, state.heave_accel_m_s2,
            state.pitch_accel_rad_s2, state.roll_accel_rad_s2, state.seat_accel_m_s2, *self._seat_m))
        for pub, corner, travel_m in zip(self._corner_pubs, sample.corners, self._travel_m):
            pub.publish(self._measurement_bytes(sec, nanosec, k, corner, travel_m))

    # -- the graph ---------------------------------------------------------------------------------

    def _graph_ready(self) -> bool:
        if self.wait_for_chassis_subscribers and \
                self._chassis_pub.get_subscription_count() < self.wait_for_chassis_subscribers:
            self._check_namespaces_match()
            return False
        if not super()._graph_ready():
            self._check_namespaces_match()
            return False
        return True

    def _waiting_for(self) -> str:
        waiting = super()._waiting_for()
        count = self._chassis_pub.get_subscription_count()
        if count < self.wait_for_chassis_subscribers:
            waiting += (f", {count} of {self.wait_for_chassis_subscribers} subscriptions on "
                        f"{self._chassis_pub.topic_name}")
        return waiting

    def _check_namespaces_match(self) -> None:
        """RunFailure if a corner has no controller while commands go to a topic that is no corner's.

        A controller started in another namespace (``-r __ns:=/frnt_left``) publishes on a
        topic the plant never reads: waiting for it would only end at ``startup_timeout_s``.
        """
        silent = [(corner, sub.topic_name) for corner, sub in zip(CORNERS, self._cmd_subs)
                  if sub.get_publisher_count() < 1]
        if not silent:
            return
        ours = {sub.topic_name for sub in self._cmd_subs}
        stray = sorted(name for name, types in self.get_topic_names_and_types()
                       if FORCE_COMMAND_TYPE in types and name not in ours and self.count_publishers(name) > 0)
        if stray:
            corner, topic = silent[0]
            raise RunFailure(f"corner {corner}: no controller publishes on {topic}, but ForceCommand goes to "
                             f"{', '.join(stray)}, which is no corner's command topic: a controller in a namespace "
                             f"other than corner_namespaces {self.corner_namespaces}")



def main(args: list[str] | None = None) -> int:
    """Run the full vehicle to the end of its scenario; the exit codes of :mod:`suspension_core.cli`."""
    return run_node(PROGRAM, VehiclePlantNode, args, run=run)


if __name__ == "__main__":
    sys.exit(main())
