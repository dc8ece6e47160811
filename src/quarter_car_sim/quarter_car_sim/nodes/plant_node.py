"""The plant node: steps a quarter-car backend and exchanges samples with a controller.

``ros2 run quarter_car_sim plant_node --ros-args --params-file config/nodes/plant/plant_two_dof.yaml``

A thin shell: its parameters (:data:`PARAMETERS`) in, ``PlantMeasurement`` and ``/clock``
(while subscribed) out every 1 ms of simulation time, ``ForceCommand`` (and the recorder's
``RecorderProgress``) in. The protocol, lockstep or real time (waiting for answers,
timeouts, controller loss, the fail-safe force, the recorder window, late and unexpected
commands), is :mod:`quarter_car_sim.pacing`; this module gives it its ports over ROS and
adds what only a graph has: waiting for the subscribers at start, and ending the run when
a second measurement publisher, or more command publishers than ``command_publishers``,
is on the topics (another graph on this ROS domain). Parameter services are served
between steps. The run ends at the scenario's duration: one summary line, exit code 0
(1 when the run failed, 2 for bad parameters: the contract of :mod:`suspension_core.cli`,
run by :func:`suspension_ros.node_runner.run_node`). In a composed graph (one process,
one executor: ``ros2 run suspension_control compose``) the node is built with that
executor and spins it while it waits for an answer (:class:`ExecutorQueue`); lockstep only.
Topics, QoS and the lockstep protocol: docs/interfaces.md; usage: docs/plant.md.
"""
from __future__ import annotations

import sys
from typing import Any

from quarter_car_sim.actuator import make_actuator
from quarter_car_sim.nodes.plant_graph import (CLOCK_TOPIC_PARAMETER, PACING_PARAMETERS, PlantGraph,
                                               actuator_file_parameter, path_parameter, run)
from quarter_car_sim.pacing import Corner, Sample
from quarter_car_sim.plant import BACKEND_CLASSES, make_backend
from quarter_car_sim.scenario import load_scenario
from suspension_core.errors import ConfigError
from suspension_core.parameters import ParameterError, ParameterSpec, ParameterTable
from suspension_core.tables import load_suspension_tables
from suspension_core.vehicle import load_vehicle
from suspension_msgs.msg import PlantMeasurement
from suspension_ros.node_runner import run_node
from suspension_ros.parameters import declare_table
from suspension_ros.qos import SAMPLE_QOS
from suspension_ros.wire import message_struct

PROGRAM = "plant_node"

#: The plant node's parameters: declared, checked (at start and at run time) and documented from here.
PARAMETERS = ParameterTable(PROGRAM, (
    ParameterSpec("backend", "two_dof", "Plant backend", choices=tuple(BACKEND_CLASSES), runtime=False),
    ParameterSpec("vehicle_file", "config/vehicle/renault_scenic.yaml",
                  "Vehicle YAML file (relative: cwd, then $SUSPENSION_ROOT)", runtime=False),
    ParameterSpec("scenario_file", "config/scenarios/step_reference.yaml",
                  "Scenario YAML file: road, duration, payload", runtime=False),
    ParameterSpec("tables", "", "Nonlinear spring/damper table file (e.g. config/vehicle/suspension_tables.yaml), "
                  "checked against the vehicle's k, c and travel; empty: linear spring", runtime=False),
    ParameterSpec("geometry_file", "config/vehicle/mujoco_geometry.yaml",
                  "MuJoCo backend: suspension geometry YAML (ignored by two_dof)", runtime=False),
    *PACING_PARAMETERS,
    ParameterSpec("measurement_topic", "/suspension/measurement", "PlantMeasurement topic", runtime=False),
    ParameterSpec("command_topic", "/suspension/force_command", "ForceCommand topic", runtime=False),
    CLOCK_TOPIC_PARAMETER,
))


class PlantNode(PlantGraph):
    """Plant node (see the module docstring). Raises ParameterError or ConfigError when set up wrong."""

    def __init__(self, executor: Any = None, **kwargs: Any) -> None:
        super().__init__(PROGRAM, executor, **kwargs)
        p = declare_table(self, PARAMETERS)
        self._check_common(p, ["measurement_topic", "command_topic", "clock_topic"])
        self.vehicle = load_vehicle(path_parameter(p, "vehicle_file", PROGRAM))
        self.scenario = load_scenario(path_parameter(p, "scenario_file", PROGRAM))
        options: dict[str, object] = {"payload": self.scenario.payload}   # None: no payload
        if p["tables"]:
            tables = load_suspension_tables(path_parameter(p, "tables", PROGRAM))
            tables.check_matches_vehicle(self.vehicle)
            options["tables"] = tables
        if p["backend"] == "mujoco":
            options["geometry_file"] = path_parameter(p, "geometry_file", PROGRAM)
        try:
            self.backend = make_backend(p["backend"], self.vehicle, self.scenario.road, **options)
        except ConfigError:
            raise
        except (ImportError, ValueError, TypeError) as exc:  # e.g. mujoco missing, a bad option
            raise ParameterError("backend", f"cannot build {p['backend']!r}: {exc}", PROGRAM) from None
        settings = self._timing(p, self.backend.sample_time_s, self.scenario.duration_s)
        self.actuator = make_actuator(actuator_file_parameter(p, PROGRAM), self.dt_s,
                                      failsafe_damping_n_s_m=self.vehicle.damping_n_s_m,
                                      resume_ramp_time_s=p["resume_ramp_time_s"], force_bound_n=p["force_bound_n"],
                                      bandwidth_hz=p["actuator_bandwidth_hz"])
        self.actuators = [self.actuator]
        self._meas_pub = self.create_publisher(PlantMeasurement, p["measurement_topic"], SAMPLE_QOS)
        # Measurements and the clock go out serialized: one struct call each (suspension_ros.wire).
        frame_id = self.backend.name.encode("utf-8")
        self._pack_measurement = message_struct(PlantMeasurement, {"header.frame_id": len(frame_id)})[0].pack
        self._frame_id, self._frame_id_length = frame_id, len(frame_id) + 1
        self._travel_m = (self.backend.travel_min_m, self.backend.travel_max_m)
        self._connect(p, PARAMETERS, settings, Corner(self.backend, self.actuator), [self._meas_pub],
                      [p["command_topic"]])

    def publish(self, k: int, sample: Sample) -> None:
        """Publish measurement ``k`` and the clock (when subscribed) at its time."""
        sec, nanosec = divmod(k * self.dt_ns, 1_000_000_000)
        if self._clock_subscribed:
            self._publish_clock(sec, nanosec)
        self._meas_pub.publish(self._measurement_bytes(sec, nanosec, k, sample, self._travel_m))


def main(args: list[str] | None = None) -> int:
    """Run the plant to the end of its scenario; the exit codes of :mod:`suspension_core.cli`."""
    return run_node(PROGRAM, PlantNode, args, run=run)


if __name__ == "__main__":
    sys.exit(main())
