"""``ros2 run suspension_control demo``: strategies compared end to end.

For each run of the demo file (default ``config/demo/bump_comparison.yaml``, the quarter
car's bump comparison; ``config/demo/full_vehicle.yaml`` the full vehicle's) on each of its
scenarios: a real ROS graph started with ``ros2 run`` (plant, the run's controller nodes,
recorder), in lockstep by default, recorded to MCAP; then ``analyze`` over the runs of each
scenario writes the report folder (comparison table and figures) and the KPI table is
printed. The full vehicle's runs have a controller node per corner, each in its corner's
namespace, or one node for the whole vehicle (:func:`load_demo_config`).

Examples
--------
    ros2 run suspension_control demo
    ros2 run suspension_control demo --scenario config/scenarios/pothole.yaml --plant two_dof
    ros2 run suspension_control demo --pacing realtime --only passive,lpv
    ros2 run suspension_control demo --config config/demo/full_vehicle.yaml

Each demo claims a ROS domain of its own (a lock file per domain: two demos, or a demo
and a test session, never share one); ``--domain-id env`` uses the environment's
``ROS_DOMAIN_ID`` instead, ``--domain-id N`` that domain. A run that lost a sample, timed
out, met a foreign publisher or could not write its log or bag fails the demo (exit 1, the
reason on one line); bad input exits 2 (the contract of :mod:`suspension_core.cli`).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from suspension_control.experiment import NodeSpec, RunError, RunSpec, claim_domain_id, run_closed_loop
from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_output_dir, one_line,
                                 print_error)
from suspension_core.errors import ConfigError
from suspension_core.full_vehicle import CORNERS, DEFAULT_CORNER_NAMESPACES, corner_namespaces_problem
from suspension_core.paths import repository_root, resolve_path
from suspension_core.yaml_io import load_yaml_file

#: The controller status topic the progress display follows by default (the controller's own).
STATUS_TOPIC = "/suspension/controller_status"
#: The ways a run names its controller nodes (exactly one per run).
CONTROLLER_KEYS = ("controller_params", "corner_params", "controller")


def _require(mapping: Any, key: str, source: Path, where: str) -> Any:
    if not isinstance(mapping, dict) or key not in mapping:
        raise ConfigError(source, f"{where}.{key}".lstrip("."), "missing")
    return mapping[key]


def _input_file(path: str | Path, source: str | Path, field: str) -> str:
    """An input the demo file names, found by the one path policy (the demo file's folder first)."""
    if not isinstance(path, (str, Path)) or not str(path):
        raise ConfigError(source, field, f"expected a file name, got {path!r}")
    return str(resolve_path(path, [Path(source).parent], source=source, field=field))


def _positive(value: Any, source: Path, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 86400:
        raise ConfigError(source, field, f"expected 0 < seconds <= 86400, got {value!r}")
    return float(value)


def load_demo_config(path: Path) -> dict[str, Any]:
    """The ``demo:`` mapping of a demo file, checked (ConfigError naming the file and field).

    A demo file names one scenario (``scenario_file``) or several (``scenarios``: a list
    of ``{label, scenario_file, duration_s}``, each run on every one). A run names its
    controller nodes in one of three ways:

    - ``controller_params: FILE``: one ``controller_node`` in the root namespace (the quarter car);
    - ``corner_params: {front_left: FILE, ...}``: one ``controller_node`` per corner of the
      full vehicle, each in its corner's namespace (``demo.corners``), all four corners given;
    - ``controller: {package, executable, params_file}``: one node for the whole vehicle
      (``pacing_parameter``: the parameter it takes the pacing in, if it has one;
      ``overrides``: parameters set on top of its params file).

    A run's ``plant_overrides`` are plant parameters for that run only (the vehicle's node
    subscribes to the chassis state too: the plant waits for it there; a semi-active damper or a
    lagged actuator: its ``actuator_file``). ``damper_file`` (optional): the damper map of the
    semi-active runs' plant, which the analysis checks their forces against (``analyze
    --damper-file``; the bag does not record the plant's files).

    Input paths (scenarios, params files, designs) are resolved by the one path policy
    (:func:`suspension_core.paths.resolve_path`: the demo file's folder, the current
    folder, the repository root) and given back absolute; outputs (``output_dir``, the
    keys of ``controller_files``) stay as written, relative to the repository root. All of
    it is checked before any process starts.
    """
    data = load_yaml_file(path)
    demo = _require(data, "demo", path, "")
    for key in ("plant", "recorder", "runs", "parameter_names"):
        _require(demo, key, path, "demo")
    if demo.get("backend", "mujoco") not in ("mujoco", "two_dof"):
        raise ConfigError(path, "demo.backend", f"must be mujoco or two_dof, got {demo['backend']!r}")
    if demo.get("pacing", "lockstep") not in ("lockstep", "realtime"):
        raise ConfigError(path, "demo.pacing", f"must be lockstep or realtime, got {demo['pacing']!r}")
    if not isinstance(demo.get("composed", False), bool):
        raise ConfigError(path, "demo.composed", f"must be true or false, got {demo['composed']!r}")
    if demo.get("duration_s") is not None:
        demo["duration_s"] = _positive(demo["duration_s"], path, "demo.duration_s")
    _load_scenarios(demo, path)
    if not isinstance(demo["runs"], list) or not demo["runs"]:
        raise ConfigError(path, "demo.runs", "must be a non-empty list")
    for node in ("plant", "recorder"):
        demo[node]["params_file"] = _input_file(_require(demo[node], "params_file", path, f"demo.{node}"), path,
                                                f"demo.{node}.params_file")
    labels = set()
    for i, run in enumerate(demo["runs"]):
        where = f"demo.runs[{i}]"
        label = _require(run, "label", path, where)
        if label in labels:
            raise ConfigError(path, f"{where}.label", f"{label!r} is the label of an earlier run too")
        labels.add(label)
        given = [key for key in CONTROLLER_KEYS if key in run]
        if len(given) != 1:
            raise ConfigError(path, where, f"run {label!r}: give exactly one of {', '.join(CONTROLLER_KEYS)} "
                              f"(its controller nodes), got {len(given) or 'none'}")
        if "controller_params" in run:
            run["controller_params"] = _input_file(run["controller_params"], path, f"{where}.controller_params")
        elif "corner_params" in run:
            corners = run["corner_params"]
            if not isinstance(corners, dict):
                raise ConfigError(path, f"{where}.corner_params", "expected a mapping corner: params file")
            unknown = sorted(set(corners) - set(CORNERS))
            if unknown:
                raise ConfigError(path, f"{where}.corner_params.{unknown[0]}", f"unknown corner (corners: "
                                  f"{', '.join(CORNERS)})")
            run["corner_params"] = {corner: _input_file(_require(corners, corner, path, f"{where}.corner_params"),
                                                        path, f"{where}.corner_params.{corner}")
                                    for corner in CORNERS}
        else:
            node = run["controller"]
            for key in ("package", "executable"):
                if not isinstance(_require(node, key, path, f"{where}.controller"), str):
                    raise ConfigError(path, f"{where}.controller.{key}", "expected a name")
            node["params_file"] = _input_file(_require(node, "params_file", path, f"{where}.controller"), path,
                                              f"{where}.controller.params_file")
        if not isinstance(run.get("plant_overrides") or {}, dict):
            raise ConfigError(path, f"{where}.plant_overrides", "expected a mapping parameter: value")
    if any("corner_params" in run for run in demo["runs"]):
        demo["corners"] = _corner_namespaces(demo, path)
    if demo.get("damper_file") is not None:
        demo["damper_file"] = _input_file(demo["damper_file"], path, "demo.damper_file")
    demo["controller_files"] = {target: _input_file(design, path, f"demo.controller_files.{target}")
                                for target, design in (demo.get("controller_files") or {}).items()}
    _check_progress(demo, path)
    return demo


def _load_scenarios(demo: dict[str, Any], path: Path) -> None:
    """Resolve ``scenario_file`` or ``scenarios`` (exactly one of them)."""
    if ("scenario_file" in demo) == ("scenarios" in demo):
        raise ConfigError(path, "demo.scenario_file", "give either scenario_file (one scenario) or scenarios "
                          "(a list), not both or neither")
    if "scenario_file" in demo:
        demo["scenario_file"] = _input_file(demo["scenario_file"], path, "demo.scenario_file")
        return
    if not isinstance(demo["scenarios"], list) or not demo["scenarios"]:
        raise ConfigError(path, "demo.scenarios", "must be a non-empty list")
    labels = set()
    for i, scenario in enumerate(demo["scenarios"]):
        where = f"demo.scenarios[{i}]"
        label = _require(scenario, "label", path, where)
        if not isinstance(label, str) or not label.replace("_", "").isalnum() or label in labels:
            raise ConfigError(path, f"{where}.label", f"expected a new name of letters, digits and _, got {label!r}")
        labels.add(label)
        scenario["scenario_file"] = _input_file(_require(scenario, "scenario_file", path, where), path,
                                                f"{where}.scenario_file")
        if scenario.get("duration_s") is not None:
            scenario["duration_s"] = _positive(scenario["duration_s"], path, f"{where}.duration_s")


def _corner_namespaces(demo: dict[str, Any], path: Path) -> dict[str, str]:
    """``demo.corners`` (corner: namespace), all four, checked by the project's one rule
    (:func:`suspension_core.full_vehicle.corner_namespaces_problem`: absolute, each ending in its
    corner's name) and against the plant's ``corner_namespaces``."""
    corners = _require(demo, "corners", path, "demo")
    if not isinstance(corners, dict):
        raise ConfigError(path, "demo.corners", "expected a mapping corner: namespace")
    unknown = sorted(set(corners) - set(CORNERS))
    if unknown:
        raise ConfigError(path, f"demo.corners.{unknown[0]}", f"unknown corner (corners: {', '.join(CORNERS)})")
    given = [_require(corners, corner, path, "demo.corners") for corner in CORNERS]
    problem = corner_namespaces_problem(given)
    if problem:
        # The rule judges each corner on its own: the field is the first corner it refuses alone.
        corner = next(corner for i, corner in enumerate(CORNERS) if corner_namespaces_problem(
            [*DEFAULT_CORNER_NAMESPACES[:i], given[i], *DEFAULT_CORNER_NAMESPACES[i + 1:]]))
        raise ConfigError(path, f"demo.corners.{corner}", problem)
    namespaces = {corner: namespace.rstrip("/") for corner, namespace in zip(CORNERS, given)}
    plant_file = demo["plant"]["params_file"]
    plant_namespaces = (demo["plant"].get("overrides") or {}).get("corner_namespaces",
                                                                  _params_file_value(plant_file, "corner_namespaces"))
    if plant_namespaces is not None:
        for i, corner in enumerate(CORNERS):
            theirs = plant_namespaces[i] if isinstance(plant_namespaces, list) and i < len(plant_namespaces) else None
            if not isinstance(theirs, str) or theirs.rstrip("/") != namespaces[corner]:
                raise ConfigError(path, f"demo.corners.{corner}", f"namespace {namespaces[corner]} but the plant "
                                  f"({plant_file}) has corner_namespaces[{i}] = {theirs!r}: the corner's controller "
                                  "would not meet the plant's topics")
    return namespaces


def _params_file_value(path: str, name: str) -> Any:
    """A parameter's value in a ROS params file (the first node section that sets it), or None."""
    try:
        data = load_yaml_file(Path(path))
    except ConfigError:
        return None  # the node itself refuses an unreadable file, in one line
    for section in (data or {}).values() if isinstance(data, dict) else ():
        params = section.get("ros__parameters") if isinstance(section, dict) else None
        if isinstance(params, dict) and name in params:
            return params[name]
    return None


def _check_progress(demo: dict[str, Any], path: Path) -> None:
    """``demo.progress``: what the progress display follows (default: the controller's status)."""
    progress = demo.setdefault("progress", {"status_topic": STATUS_TOPIC})
    if not isinstance(progress, dict):
        raise ConfigError(path, "demo.progress", "expected a mapping")
    if "recorder_progress_topic" in progress:
        _require(progress, "counted_topic", path, "demo.progress")
        step = progress.setdefault("sample_time_s", 0.001)
        if isinstance(step, bool) or not isinstance(step, (int, float)) or not 0 < step < 1:
            raise ConfigError(path, "demo.progress.sample_time_s", f"expected 0 < seconds < 1, got {step!r}")
    else:
        progress.setdefault("status_topic", STATUS_TOPIC)


def ensure_controller_files(demo: dict[str, Any]) -> None:
    """Synthesize any shipped vertex-controller file that is missing (relative to the repository root)."""
    for target, design in demo["controller_files"].items():
        target_path = repository_root() / target
        if target_path.exists():
            continue
        print(f"[demo] {target} is missing: synthesizing it from {design}", flush=True)
        target_path.parent.mkdir(parents=True, exist_ok=True)
        cmd = ["ros2", "run", "suspension_control", "synthesize", design, "--output", str(target_path)]
        if subprocess.run(cmd).returncode != 0:
            raise RunError(f"synthesis of {target} from {design} failed")


@dataclass
class ScenarioRuns:
    """The runs of a demo on one scenario, and where their bags, logs and report go."""

    label: str              # "" for a demo file with one scenario_file
    scenario_file: str
    duration_s: float | None  # what the plant is told (None: the scenario's own)
    output_dir: Path
    specs: list[RunSpec]
    damper_file: str | None = None  # the semi-active runs' damper map, for the analysis

    @property
    def expected_duration_s(self) -> float | None:
        """The simulated time every run should reach."""
        return self.duration_s or scenario_duration_s(Path(self.scenario_file))


def demo_scenarios(demo: dict[str, Any]) -> list[dict[str, Any]]:
    """The demo's scenarios as ``{label, scenario_file, duration_s}`` (label "" for a single ``scenario_file``)."""
    if "scenarios" in demo:
        return [dict(s, duration_s=demo.get("duration_s") or s.get("duration_s")) for s in demo["scenarios"]]
    return [{"label": "", "scenario_file": demo["scenario_file"], "duration_s": demo.get("duration_s")}]


def build_scenario_runs(demo: dict[str, Any], output_dir: Path, only: set[str] | None = None, *,
                        composed: bool | None = None) -> list[ScenarioRuns]:
    """The runs of a demo file (:func:`load_demo_config`) per scenario, with the scenario, backend,
    pacing and duration applied; ``composed`` (default: the file's ``composed``): each run one
    process (lockstep). ``duration_s`` of the demo (``--duration``) wins over a scenario's."""
    composed = demo.get("composed", False) if composed is None else composed
    groups = []
    for scenario in demo_scenarios(demo):
        folder = output_dir / scenario["label"] if scenario["label"] else output_dir
        specs = [_run_spec(demo, run, scenario, folder, composed)
                 for run in demo["runs"] if not only or run["label"] in only]
        groups.append(ScenarioRuns(scenario["label"], scenario["scenario_file"], scenario["duration_s"], folder,
                                   specs, demo.get("damper_file")))
    return groups


def build_run_specs(demo: dict[str, Any], output_dir: Path, only: set[str] | None = None, *,
                    composed: bool | None = None) -> list[RunSpec]:
    """Every RunSpec of a demo file, scenario after scenario (:func:`build_scenario_runs`)."""
    return [spec for group in build_scenario_runs(demo, output_dir, only, composed=composed) for spec in group.specs]


def _run_spec(demo: dict[str, Any], run: dict[str, Any], scenario: dict[str, Any], folder: Path,
              composed: bool) -> RunSpec:
    names = demo["parameter_names"]
    pacing = demo.get("pacing", "lockstep")
    label = run["label"]
    bag = folder / "runs" / f"{label}.mcap"
    plant_cfg = demo["plant"]
    plant_params = {names["plant_scenario"]: scenario["scenario_file"]}
    if "plant_backend" in names:  # the quarter car's plant has two backends, the full vehicle's one
        plant_params[names["plant_backend"]] = demo.get("backend", "mujoco")
    plant_params[names["plant_pacing"]] = pacing
    plant_params[names["plant_wait_for_subscribers"]] = int(plant_cfg.get("wait_for_subscribers", 2))
    if scenario["duration_s"]:
        plant_params[names.get("plant_duration", "duration_s")] = scenario["duration_s"]
    plant = NodeSpec(plant_cfg.get("package", "quarter_car_sim"), plant_cfg.get("executable", "plant_node"),
                     plant_cfg["params_file"], {**plant_params, **(plant_cfg.get("overrides") or {}),
                                                **(run.get("plant_overrides") or {})})
    pace = {names["controller_pacing"]: pacing}
    if "controller_params" in run:
        controllers = [NodeSpec("suspension_control", "controller_node", run["controller_params"], dict(pace))]
    elif "corner_params" in run:
        controllers = [NodeSpec("suspension_control", "controller_node", run["corner_params"][corner], dict(pace),
                                namespace=demo["corners"][corner]) for corner in CORNERS]
    else:
        node = run["controller"]
        pace = {node["pacing_parameter"]: pacing} if node.get("pacing_parameter") else {}
        controllers = [NodeSpec(node["package"], node["executable"], node["params_file"],
                                {**pace, **(node.get("overrides") or {})})]
    rec_cfg = demo["recorder"]
    recorder = NodeSpec(rec_cfg.get("package", "suspension_control"), rec_cfg.get("executable", "recorder"),
                        rec_cfg["params_file"],
                        {names["recorder_output"]: str(bag), **(rec_cfg.get("overrides") or {})})
    return RunSpec(label, plant, controllers, recorder, bag, folder / "logs", composed=composed)


class SimTimeProgress:
    """Shows the simulation time of the running graph, from one of two sources (``demo.progress``).

    - ``status_topic`` (the quarter car's default): the stamps of the controller's status,
      10 per simulated second; /clock would come 1,000 times, each one a message the plant
      sends across processes just for this display.
    - ``recorder_progress_topic`` with ``counted_topic`` and ``sample_time_s``: the
      recorder's progress (published anyway, for the lockstep plant's flow control, at
      least every 100 messages and every 0.1 s), the messages of ``counted_topic`` written
      so far times the sample time. Every run has a recorder, whatever its controllers.
    """

    def __init__(self, label: str, duration_s: float | None, status_topic: str = STATUS_TOPIC, *,
                 recorder_progress_topic: str | None = None, counted_topic: str | None = None,
                 sample_time_s: float = 0.001) -> None:
        import rclpy

        self._rclpy = rclpy
        self._context = rclpy.context.Context()
        rclpy.init(context=self._context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self._node = rclpy.create_node("demo_progress", context=self._context)
        self._executor = rclpy.executors.SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self.sim_time_s = 0.0
        self._label = label
        self._duration_s = duration_s
        self._last_print = 0.0
        self._tty = sys.stdout.isatty()
        if recorder_progress_topic:
            from suspension_msgs.msg import RecorderProgress
            from suspension_ros.qos import PROGRESS_QOS

            self._counted_topic, self._sample_time_s = counted_topic, sample_time_s
            self._node.create_subscription(RecorderProgress, recorder_progress_topic, self._on_progress,
                                           PROGRESS_QOS)
        else:
            from suspension_msgs.msg import ControllerStatus

            self._node.create_subscription(ControllerStatus, status_topic, self._on_status, 10)

    @classmethod
    def for_demo(cls, demo: dict[str, Any], label: str, duration_s: float | None) -> "SimTimeProgress":
        """The display ``demo.progress`` asks for."""
        return cls(label, duration_s, **demo.get("progress", {}))

    def _on_status(self, msg: Any) -> None:
        self.sim_time_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_progress(self, msg: Any) -> None:
        if self._counted_topic in msg.topics:
            written = msg.messages_written[list(msg.topics).index(self._counted_topic)]
            self.sim_time_s = max(0, written - 1) * self._sample_time_s  # sample 0 is at t = 0

    def poll(self) -> None:
        self._executor.spin_once(timeout_sec=0.0)
        now = time.monotonic()
        if now - self._last_print < (0.2 if self._tty else 2.0):
            return
        self._last_print = now
        total = f" / {self._duration_s:.1f}" if self._duration_s else ""
        line = f"  [{self._label}] simulated {self.sim_time_s:6.2f}{total} s"
        print(("\r" + line) if self._tty else line, end="" if self._tty else "\n", flush=True)

    def close(self) -> None:
        if self._tty:
            print()
        self._node.destroy_node()
        self._executor.shutdown()
        self._rclpy.shutdown(context=self._context)


def _scenario_value(path: Path, *keys: str) -> float | None:
    """A number the scenario file states under ``scenario:`` (``keys``: nested), or None.

    The plant checks the file when it starts; the demo only reads what it can for its own use.
    """
    try:
        data = load_yaml_file(path)
        value: Any = data.get("scenario", data) if isinstance(data, dict) else {}
        for key in keys:
            value = value.get(key)
        return float(value) if value is not None else None
    except (ConfigError, AttributeError, TypeError, ValueError):
        return None


def scenario_duration_s(path: Path) -> float | None:
    """The scenario's duration if the file states one (for the progress display only)."""
    return _scenario_value(path, "duration_s")


def scenario_speed_m_s(path: Path) -> float | None:
    """The road's speed if the scenario states one (``road.speed_m_s``: the distance of the energy per km)."""
    speed = _scenario_value(path, "road", "speed_m_s")
    return speed if speed is not None and speed > 0 else None


def analyse(group: ScenarioRuns) -> None:
    """Analyse the runs of one scenario into ``<output>/report`` (RunError if a run is incomplete)."""
    bags = [str(spec.bag_path) for spec in group.specs]
    labels = [spec.label for spec in group.specs]
    # The one call site of the analysis. `analyze` tells a full-vehicle bag (a ChassisState topic)
    # from a quarter car's: the four corners' KPIs, the chassis' and the ISO 2631 axes, or the one corner's.
    cmd = ["ros2", "run", "suspension_control", "analyze", *bags, "--labels", *labels,
           "--output", str(group.output_dir / "report")]
    duration = group.expected_duration_s
    if duration:  # a run that ended early is incomplete too
        cmd += ["--expect-duration", f"{duration:g}"]
    speed = scenario_speed_m_s(Path(group.scenario_file))
    if speed:  # the energy per km of the actuators
        cmd += ["--speed", f"{speed:g}"]
    if group.damper_file:  # a semi-active run's forces outside the map fail the analysis
        cmd += ["--damper-file", group.damper_file]
    if subprocess.run(cmd).returncode != 0:  # 1: a run incomplete or a damper force not its own (named above)
        raise RunError("the analysis failed, found an incomplete run or a semi-active force outside the damper's "
                       "map (see above)")


def main(args: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ros2 run suspension_control demo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="config/demo/bump_comparison.yaml", help="demo file")
    parser.add_argument("--scenario", help="scenario YAML (default: the demo file's, the -4 cm step)")
    parser.add_argument("--plant", choices=["mujoco", "two_dof"], help="plant backend")
    parser.add_argument("--pacing", choices=["lockstep", "realtime"], help="plant and controller pacing")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="simulated seconds per run (default: the scenario's duration)")
    parser.add_argument("--composed", action="store_true",
                        help="each run as one process on one executor (ros2 run suspension_control compose; "
                             "lockstep only), about 5x faster than three processes")
    parser.add_argument("--only", help="comma-separated run labels to run (default: all)")
    parser.add_argument("--output", help="output folder (default: the demo file's output_dir)")
    parser.add_argument("--skip-runs", action="store_true", help="only analyse the bags already there")
    parser.add_argument("--domain-id", default="auto", metavar="auto|env|N",
                        help="ROS domain of the runs: auto (default: a free one, claimed), env (the environment's "
                             "ROS_DOMAIN_ID) or a number (claimed)")
    ns = parser.parse_args(args)

    try:
        config = resolve_path(ns.config, source="--config", field="demo file")
        demo = load_demo_config(config)
        if ns.scenario:
            scenario = str(resolve_path(ns.scenario, source="--scenario", field="scenario file"))
            if "scenarios" in demo:  # the one scenario instead of the file's list
                demo["scenarios"] = [{"label": Path(scenario).stem, "scenario_file": scenario}]
            else:
                demo["scenario_file"] = scenario
    except ConfigError as exc:
        print_error("demo", exc)
        return EXIT_USAGE
    if ns.plant:
        if "plant_backend" not in demo["parameter_names"]:
            print_error("demo", f"--plant: the plant of {ns.config} ({demo['plant'].get('executable')}) has one "
                        "backend")
            return EXIT_USAGE
        demo["backend"] = ns.plant
    if ns.pacing:
        demo["pacing"] = ns.pacing
    composed = ns.composed or demo.get("composed", False)
    if composed and demo.get("pacing", "lockstep") != "lockstep":
        print_error("demo", "--composed runs in lockstep only (the pacing is realtime)")
        return EXIT_USAGE
    if ns.duration is not None:
        if not 0 < ns.duration <= 86400:
            print_error("demo", f"--duration: expected 0 < S <= 86400 simulated seconds, got {ns.duration:g}")
            return EXIT_USAGE
        demo["duration_s"] = ns.duration
    output_dir = repository_root() / (ns.output or demo.get("output_dir", "out/demo"))
    only = set(ns.only.split(",")) if ns.only else None
    groups = build_scenario_runs(demo, output_dir, only, composed=composed)
    specs = [spec for group in groups for spec in group.specs]
    if not specs:
        print_error("demo", f"no run matches --only {ns.only}")
        return EXIT_USAGE
    try:
        check_output_dir(output_dir)
        os.environ["ROS_DOMAIN_ID"] = str(_claim_domain(ns.domain_id))
    except (UsageError, RunError) as exc:
        print_error("demo", exc)
        return EXIT_USAGE
    scenarios = ", ".join(f"{g.label} {g.scenario_file}" if g.label else g.scenario_file for g in groups)
    backend = f", plant {demo.get('backend')}" if "plant_backend" in demo["parameter_names"] else ""
    print(f"[demo] scenario {scenarios}{backend}, pacing {demo.get('pacing')}"
          f"{', composed' if composed else ''}, "
          f"{len(specs)} run(s), ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, output {output_dir}", flush=True)
    t0 = time.monotonic()
    try:
        if not ns.skip_runs:
            ensure_controller_files(demo)
            i = 0
            for group in groups:
                for spec in group.specs:
                    i += 1
                    title = f"{group.label}/{spec.label}" if group.label else spec.label
                    print(f"[demo] run {i}/{len(specs)}: {title}", flush=True)
                    progress = SimTimeProgress.for_demo(demo, title, group.expected_duration_s)
                    try:
                        result = run_closed_loop(spec, on_poll=progress.poll)
                    except RunError as exc:
                        raise RunError(f"{group.label}: {exc}" if group.label else str(exc)) from None
                    finally:
                        progress.close()
                    print(f"[demo] run {title} done in {result.wall_time_s:.1f} s -> {result.bag_path}",
                          flush=True)
        for group in groups:
            print(f"[demo] analysing the runs{' on ' + group.label if group.label else ''}", flush=True)
            analyse(group)
    except RunError as exc:
        print(f"[demo] FAILED: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:  # a log, bag or report that cannot be written: the job failed, in one line
        print(f"[demo] FAILED: {one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("\n[demo] interrupted", file=sys.stderr)
        return 130
    reports = ", ".join(str(group.output_dir / "report") for group in groups)
    print(f"[demo] done in {time.monotonic() - t0:.1f} s; report: {reports}", flush=True)
    pages = ", ".join(str(group.output_dir / "report" / "report.html") for group in groups)
    print(f"[demo] HTML report (open in a browser): {pages}", flush=True)
    return EXIT_OK


def _claim_domain(choice: str) -> int:
    """The ROS domain of ``--domain-id`` (auto, env or a number); RunError or UsageError."""
    if choice == "auto":
        return claim_domain_id()
    if choice == "env":
        value = os.environ.get("ROS_DOMAIN_ID", "")
        if not value.isdigit():
            raise UsageError(f"--domain-id env: ROS_DOMAIN_ID is {value!r}, not a domain number")
        return int(value)  # the user's choice: not claimed, other programs may share it
    if not choice.isdigit():
        raise UsageError(f"--domain-id: expected auto, env or a number, got {choice!r}")
    return claim_domain_id(int(choice))


if __name__ == "__main__":
    sys.exit(main())
