"""controller_node under faults, bad input and other processes (issue 11), with real processes over DDS.

Rows of the fault table (docs/controller.md "Faults and fail-safe"): safety parameters
closed at run time, bounded run-time file loading that never holds up the answers,
sequence numbers and stamps, fade-in after a (re)start or resume, the command-line
contract. The node runs as its own process (``ros2 run``); the plant is the real plant
node, or the test's in-process stand-in where the test must publish what no plant would
(duplicates, forged sequence numbers, bad stamps).
"""
from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from test_controller_node import EXAMPLE_LTI, TEST_SCHEDULE, PlantStandIn, controller_argv, sine, write_test_lpv_file
from test_controller_node_plant import Listener

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parents[2]
TOP = (1 << 64) - 1
LPV_PARAMS = yaml.safe_load((REPO / "config/nodes/controller/lpv.yaml").read_text())["controller_node"]["ros__parameters"]
FORCE_LIMIT_N = LPV_PARAMS["force_limit_n"]
TRANSFER_STEP_N = 2 * FORCE_LIMIT_N * LPV_PARAMS["sample_time_s"] / LPV_PARAMS["transfer_time_s"]  # 60 N
RECOVERY = LPV_PARAMS["recovery_samples"]
FAILSAFE_C = LPV_PARAMS["failsafe_damping_n_s_m"]


@pytest.fixture
def stand_in(rclpy_context):
    plant = PlantStandIn(rclpy_context)
    yield plant
    plant.close()


@pytest.fixture
def listener(rclpy_context):
    node = LiveListener(rclpy_context)
    yield node
    node.close()


class LiveListener(Listener):
    """The plant test's listener, with a look at the newest measurement while the run goes on."""

    def measurement_count(self) -> int:
        return len(self._raw["measurement"])

    def command_count(self) -> int:
        return len(self._raw["command"])

    def newest_measurement(self):
        from rclpy.serialization import deserialize_message
        raw = self._raw["measurement"]
        return deserialize_message(raw[-1], self.measurement_sub.msg_type) if raw else None

    def newest_command(self):
        from rclpy.serialization import deserialize_message
        raw = self._raw["command"]
        return deserialize_message(raw[-1], self.command_sub.msg_type) if raw else None

    def commands_in_order(self) -> list:
        """Every command received, in arrival order (after :meth:`close`)."""
        from rclpy.serialization import deserialize_message
        return [deserialize_message(data, self.command_sub.msg_type) for data in self._raw["command"]]


def wait_until(condition, timeout_s: float, what: str, poll_s: float = 0.01):
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(poll_s)


def publish(stand_in: PlantStandIn, sequence: int, sample=(0.001, 0.0, 0.0), stamp_ns: int | None = None) -> None:
    """A measurement with any sequence number and stamp (default: the plant's, sequence x 1 ms)."""
    msg = stand_in.msg_type()
    stamp_ns = sequence * 1_000_000 if stamp_ns is None else stamp_ns
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    msg.sequence = sequence
    msg.deflection_m, msg.deflection_rate_m_s, msg.sprung_accel_m_s2 = sample
    msg.travel_min_m, msg.travel_max_m = -0.09, 0.05
    stand_in.pub.publish(msg)


def answer(stand_in: PlantStandIn, sequence: int, sample=(0.001, 0.0, 0.0), stamp_ns: int | None = None,
           timeout_s: float = 10.0):
    """Lockstep: publish and wait for the command answering that sequence number (the newest one)."""
    with stand_in._cond:
        before = len(stand_in.command_list)
    publish(stand_in, sequence, sample, stamp_ns)
    with stand_in._cond:
        assert stand_in._cond.wait_for(lambda: any(c.measurement_sequence == sequence
                                                   for c in stand_in.command_list[before:]), timeout_s), \
            f"no answer to measurement {sequence}"
        return next(c for c in reversed(stand_in.command_list) if c.measurement_sequence == sequence)


def start_controller(start_process, *overrides: str, params_file: str = "lpv.yaml"):
    return start_process(controller_argv(params_file, *overrides), name="controller")


# ============================================================================ row 1: safety net closed


def test_safety_parameters_are_read_only_or_tighten_only(start_process, stand_in, tmp_path: Path) -> None:
    """Any process on the domain may call set_parameters: nothing it sets can loosen the safety net."""
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_controller(start_process, "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                            "max_deflection_rate_m_s:=4.0")  # the start value is the envelope's bound
    stand_in.wait_for_controller()
    k = 0
    for k in range(150):
        stand_in.step(k, *sine(k))
    refused = {  # name: (value, words of the reason)
        "force_limit_n": (1e5, ["read-only", "force_limit_n"]),
        "failsafe_damping_n_s_m": (0.0, ["read-only", "failsafe_damping_n_s_m"]),
        "max_deflection_rate_m_s": (4.5, ["max_deflection_rate_m_s", "4.0"]),
        "max_sprung_accel_m_s2": (1e4, ["max_sprung_accel_m_s2", "200.0"]),
        "deflection_margin_m": (0.5, ["deflection_margin_m", "0.02"]),
        "stale_timeout_s": (5.0, ["stale_timeout_s", "0.02"]),
        "divergence_force_factor": (1e3, ["divergence_force_factor", "10.0"]),
        "recovery_samples": (1, ["recovery_samples", "20"]),
        "transfer_time_s": (0.0, ["transfer_time_s", "0.1"]),
    }
    for name, (value, words) in refused.items():
        (result,) = stand_in.set_parameters(**{name: value})
        assert not result.successful, name
        for word in words:
            assert word in result.reason, (name, result.reason)
    (lowered,) = stand_in.set_parameters(force_limit_n=100.0)  # lowering would also weaken the fail-safe damping
    assert not lowered.successful and "read-only" in lowered.reason
    # Tightening is allowed, and takes effect: a 3.5 m/s rate is now implausible.
    for k in range(k + 1, k + 200):
        stand_in.step(k, *sine(k))  # past the transfer of the previous (refused: none) change
    (result,) = stand_in.set_parameters(max_deflection_rate_m_s=3.0)
    assert result.successful, result.reason
    for k in range(k + 1, k + 150):
        stand_in.step(k, *sine(k))
    cmd = stand_in.step(k + 1, 0.0, 3.5, 0.0)
    assert cmd.failsafe
    # Back up to the start value is within the envelope; above it is not.
    for k in range(k + 2, k + 200):
        stand_in.step(k, *sine(k))
    assert stand_in.set_parameters(max_deflection_rate_m_s=4.0)[0].successful
    assert not stand_in.set_parameters(max_deflection_rate_m_s=4.01)[0].successful
    assert proc.running()


def billion_laughs() -> str:
    text = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    previous = "a"
    for name in "bcdefghi":
        text += f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]\n"
        previous = name
    return text


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_runtime_controller_file_bomb_dev_zero_and_fifo_are_refused_while_answering(
        start_process, stand_in, tmp_path: Path, mode: str) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_controller(start_process, f"mode:={mode}", f"controller_file:={lpv_file}", *TEST_SCHEDULE)
    stand_in.wait_for_controller()
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(billion_laughs())
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    hostile = {bomb: "MAX_YAML_ALIAS_NODES", Path("/dev/zero"): "character device", fifo: "FIFO"}
    k = 0
    for path, words in hostile.items():
        if mode == "lockstep":
            for k in range(k, k + 150):
                stand_in.step(k, *sine(k))
        else:
            for k in range(k, k + 150):
                stand_in.publish(k, *sine(k))
                time.sleep(0.001)
        with stand_in._cond:
            before = len(stand_in.command_list)
        (result,) = stand_in.set_parameters(controller_file=str(path))
        assert not result.successful and str(path) in result.reason and words in result.reason, result.reason
        # Still answering, with the law it had.
        if mode == "lockstep":
            k += 1
            cmd = stand_in.step(k, *sine(k))
            assert not cmd.failsafe and len(cmd.vertex_weights) == 2
        else:
            with stand_in._cond:
                assert stand_in._cond.wait_for(lambda: len(stand_in.command_list) > before + 100, 10.0)
    status = stand_in.wait_status(lambda s: s.controller_file == str(lpv_file) and s.updates > 0)
    assert status.strategy == "lpv"
    assert proc.running() and "Traceback" not in proc.output()


def write_large_lpv_file(path: Path, write_controller_file, lowpass_controller, order: int = 60) -> Path:
    """A valid LPV file of ``order`` states (a chain of 200 Hz low passes): seconds to load and build, not ms."""
    return write_controller_file(path, [lowpass_controller(5000.0, 200.0, 500.0, order),
                                        lowpass_controller(1250.0, 200.0, 1000.0, order)])


def test_a_runtime_load_never_holds_up_the_lockstep_answers(start_process, stand_in, tmp_path: Path,
                                                           write_controller_file, lowpass_controller) -> None:
    """A large controller file takes a while to load and build: the answers go on meanwhile."""
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    large = write_large_lpv_file(tmp_path / "large.yaml", write_controller_file, lowpass_controller)
    start_controller(start_process, "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                     "load_timeout_s:=60.0")  # however loaded the machine
    stand_in.wait_for_controller()
    for k in range(150):
        stand_in.step(k, *sine(k))
    from rcl_interfaces.srv import SetParametersAtomically
    from rclpy.parameter import Parameter
    client = stand_in.node.create_client(SetParametersAtomically, "/controller_node/set_parameters_atomically")
    assert client.wait_for_service(timeout_sec=10.0)
    change = {"controller_file": str(large)}
    # A first call (refused) so that the request and reply paths are matched: the next request
    # is served at once, not once discovery catches up (meanwhile anything could be answered).
    warm_up = client.call_async(SetParametersAtomically.Request(
        parameters=[Parameter("rho_min", value=0.95).to_parameter_msg()]))
    wait_until(warm_up.done, 10.0, "the first reply")
    assert not warm_up.result().result.successful
    replied = threading.Event()
    future = client.call_async(SetParametersAtomically.Request(
        parameters=[Parameter(name, value=value).to_parameter_msg() for name, value in change.items()]))
    future.add_done_callback(lambda _f: replied.set())  # when the reply arrives
    k, answered_meanwhile = 150, 0
    while not replied.is_set():
        stand_in.step(k, *sine(k))
        k += 1
        answered_meanwhile += not replied.is_set()
    assert future.result().result.successful, future.result().result.reason
    # Had the parameter service run in the answering thread, its reply would have come before
    # any answer to a measurement published after the request.
    assert answered_meanwhile >= 3
    for k in range(k, k + 200):  # lockstep: a status every 100 answers
        stand_in.step(k, *sine(k))
    status = stand_in.wait_status(lambda s: s.controller_file == str(large), timeout_s=10.0)
    assert status.strategy == "lpv"


def test_a_build_beyond_load_timeout_is_refused_and_the_law_stays(start_process, stand_in, tmp_path: Path) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_controller(start_process, "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                            "load_timeout_s:=0.001")
    stand_in.wait_for_controller()
    for k in range(150):
        stand_in.step(k, *sine(k))
    (result,) = stand_in.set_parameters(atomically=True, controller_file=str(EXAMPLE_LTI), strategy="lti")
    assert not result.successful and "load_timeout_s" in result.reason and "example_lti.yaml" in result.reason
    k = 150
    for k in range(150, 300):
        cmd = stand_in.step(k, *sine(k))
        assert len(cmd.vertex_weights) == 2  # still the LPV law
    status = stand_in.wait_status(lambda s: s.updates >= 300)
    assert status.strategy == "lpv" and status.controller_file == str(lpv_file)
    assert proc.running()


# ============================================================================ row 4: sequence numbers and stamps


def test_lockstep_sequence_faults_are_counted_never_raised(start_process, stand_in, tmp_path: Path) -> None:
    """Duplicates, a gap, backward jumps, a forged 2**64 - 1, bad stamps: counted and reported, status goes on."""
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    proc = start_controller(start_process, "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                            "status_rate_hz:=100.0")  # a status every 10 updates
    stand_in.wait_for_controller()
    for k in range(150):
        assert not answer(stand_in, k).failsafe or k < RECOVERY - 1
    # A duplicate of 149: not answered a second time (a second update would step the state twice).
    publish(stand_in, 149)
    cmd = answer(stand_in, 150)
    with stand_in._cond:
        assert [c.measurement_sequence for c in stand_in.command_list].count(149) == 1
    assert not cmd.failsafe
    # A gap of 3 samples (151-153 lost): in order, counted as missed.
    assert not answer(stand_in, 154).failsafe
    for k in range(155, 200):
        answer(stand_in, k)
    # A forged 2**64 - 1 (an outlier): answered in fail-safe, then the plant's stream goes on.
    forged = answer(stand_in, TOP, stamp_ns=0)
    assert forged.failsafe
    assert answer(stand_in, 200).failsafe  # recovery: 20 good samples
    # A stray old sample (backward), answered in fail-safe too.
    assert answer(stand_in, 120).failsafe
    for k in range(201, 260):
        cmd = answer(stand_in, k)
    assert not cmd.failsafe  # recovered
    # Stamps: negative, far in the future, not sequence x 1 ms.
    answer(stand_in, 260, stamp_ns=-5_000_000)
    answer(stand_in, 261, stamp_ns=2_000_000_000 * 1_000_000_000)
    answer(stand_in, 262, stamp_ns=262_000_000 + 700_000)
    for k in range(263, 300):
        answer(stand_in, k)
    status = stand_in.wait_status(lambda s: s.updates >= 290)  # 299 answers: the duplicate was not one
    assert status.sequence_gaps == 3 and status.missed_periods == 3  # not inflated by duplicates or jumps back
    assert status.duplicate_measurements == 1
    assert status.backward_jumps == 2 and status.forward_jumps == 0  # 2**64 - 1 is just behind 0 modulo 2**64
    assert status.implausible_stamps == 4  # the forged one's too
    assert status.interrupted_inputs == 2
    assert status.sequence_wraps == 0
    seen = 0
    with stand_in._cond:
        for s in stand_in.statuses:
            seen |= s.fault_flags
    assert seen & status.FAULT_SEQUENCE and seen & status.FAULT_INPUT_INTERRUPTED
    assert seen & status.FAULT_IMPLAUSIBLE_STAMP
    assert "update failed" not in proc.output() and "[ERROR]" not in proc.output()
    # The status goes on (the forged number once stopped it for good).
    for k in range(300, 320):
        answer(stand_in, k)
    assert stand_in.wait_status(lambda s: s.updates >= 310)


def test_sequence_wrap_around_is_in_order(start_process, stand_in, tmp_path: Path) -> None:
    lpv_file = write_test_lpv_file(tmp_path / "lpv.yaml")
    start_controller(start_process, "mode:=lockstep", f"controller_file:={lpv_file}", *TEST_SCHEDULE,
                     "status_rate_hz:=100.0")
    stand_in.wait_for_controller()
    first = TOP - 199
    sequences = [(first + i) % (1 << 64) for i in range(400)]  # ... 2**64 - 1, 0, 1, ...
    commands = [answer(stand_in, k, stamp_ns=0) for k in sequences]
    assert not any(c.failsafe for c in commands[RECOVERY:])  # the wrap is no jump
    status = stand_in.wait_status(lambda s: s.updates >= 400)
    assert status.sequence_wraps == 1 and status.sequence_gaps == 0 and status.interrupted_inputs == 0
    assert status.backward_jumps == status.forward_jumps == 0


# ============================================================================ row 4: fade-in after a stop or restart


def start_plant(start_process, pacing: str, *overrides: str):
    config = "plant_two_dof.yaml" if pacing == "lockstep" else "plant_two_dof_realtime.yaml"
    argv = ["ros2", "run", "quarter_car_sim", "plant_node", "--ros-args",
            "--params-file", str(REPO / "config/nodes/plant" / config),
            "-p", f"scenario_file:={REPO / 'config/scenarios/iso8608_class_c.yaml'}",
            "-p", "wait_for_subscribers:=2"]  # the controller and the listener
    for item in overrides:
        argv += ["-p", item]
    return start_process(argv, name="plant")


def replay_runtime(measurements: dict, first: int, count: int) -> list[float]:
    """The controller's commands for ``first .. first + count - 1`` computed here, from a fresh runtime.

    A fresh ControllerRuntime starts in fail-safe and takes over at the recovery_samples-th
    good measurement, as the node does after a fault.
    """
    from suspension_control.runtime.configuration import build_controller
    from suspension_control.runtime.supervisor import ControllerRuntime
    setup = build_controller(LPV_PARAMS)
    runtime = ControllerRuntime(setup.strategy, setup.settings)
    out = []
    for k in range(first, first + count):
        m = measurements[k]
        out.append(runtime.step(m.deflection_m, m.deflection_rate_m_s, m.sprung_accel_m_s2))
    return out


def the_law_alone(measurements: dict, first: int, count: int) -> list[float]:
    """The strategy alone from a reset state at ``first``: its force clipped to the bound, state conditioned on it."""
    from suspension_control.runtime.configuration import build_controller
    strategy = build_controller(LPV_PARAMS).strategy
    out = []
    for k in range(first, first + count):
        m = measurements[k]
        applied = min(max(strategy.compute(m.deflection_m, m.deflection_rate_m_s, m.sprung_accel_m_s2),
                          -FORCE_LIMIT_N), FORCE_LIMIT_N)
        strategy.commit(applied)
        out.append(applied)
    return out


def check_fade_in(measurements: dict, first: int, commands: dict) -> None:
    """From the fault (or start) at ``first`` on: fail-safe, then a transfer within 60 N per sample beyond the laws.

    Observed: the force the plant applied over each step (``applied_force_n`` of the next
    measurement), which is the controller's command (the plant's own rate limit is off) or,
    over a step it got no answer for, the plant's fail-safe: both laws are the same passive
    damper. The transfer's command is ``F = F_fs + w (F_new - F_fs)``, w rising by dt / T per
    sample, so ``dF = (1 - w) dF_fs + w dF_new + dw (F_new - F_fs)``: at most the larger of
    the two laws' own changes plus ``2 force_limit_n dt / T``. The forces are also compared
    with the runtime run here on the same measurements, and the ``failsafe`` flag of the
    commands this process received (it may have missed a restarted controller's first ones,
    before discovery matched it).
    """
    forces = {k: m.applied_force_n for k, m in ((k - 1, m) for k, m in measurements.items())}

    def failsafe(k: int) -> float:
        return min(max(-FAILSAFE_C * measurements[k].deflection_rate_m_s, -FORCE_LIMIT_N), FORCE_LIMIT_N)

    recovered = next(k for k in range(first, max(forces) + 1) if abs(forces[k] - failsafe(k)) > 1e-9)
    assert recovered - first >= RECOVERY - 1  # recovery_samples good ones, the fault (if any) not one of them
    for k in range(first, recovered):
        assert k not in commands or commands[k].failsafe, k
    assert recovered not in commands or not commands[recovered].failsafe
    span = 200  # the 100-sample transfer and as long again in full
    replay_from = recovered - (RECOVERY - 1)  # a fresh runtime recovers at its recovery_samples-th good sample
    expected = replay_runtime(measurements, replay_from, RECOVERY - 1 + span)
    got = [forces[k] for k in range(replay_from, recovered + span)]
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-6)
    law = the_law_alone(measurements, recovered, span)
    applied = [forces[k] for k in range(first - 1, recovered + span)]  # from the step before the fault on
    own = []
    for k in range(first - 1, recovered + span - 1):  # the change from step k to step k + 1
        change = FAILSAFE_C * abs(measurements[k + 1].deflection_rate_m_s - measurements[k].deflection_rate_m_s)
        j = k - recovered
        if 0 <= j < span - 1:
            change = max(change, abs(law[j + 1] - law[j]))
        own.append(change)
    excess = np.abs(np.diff(applied)) - np.array(own) - TRANSFER_STEP_N
    assert np.all(excess <= 1e-6), f"largest excess {excess.max():.1f} N at step {first - 1 + int(excess.argmax())}"
    assert got[-1] == pytest.approx(law[-1], rel=1e-9, abs=1e-6)  # the law in full after the transfer


@pytest.mark.slow
def test_lockstep_sigstop_sigcont_fades_in_from_the_failsafe(start_process, listener) -> None:
    """The plant goes on without the stopped controller; the resumed one must not step to its old law's output.

    (The controller before this check applied its full output at once: about 400-600 N in
    one sample here, against a bound of 60 N plus the laws' own change.)
    """
    controller = start_controller(start_process, "mode:=lockstep")
    wait_until(lambda: listener.command_sub.get_publisher_count() >= 1 or not controller.running(), 30.0,
               "the controller's publisher")
    # The plant declares the stopped controller lost and goes on at full speed with its
    # fail-safe force, and applies our commands as they come back (no rate limit of its
    # own): the controller's fade-in is what is checked.
    plant = start_plant(start_process, "lockstep", "on_controller_loss:=failsafe", "controller_loss_timeout_s:=0.5",
                        "resume_ramp_time_s:=0.0", "duration_s:=600.0")  # stopped below
    wait_until(lambda: listener.measurement_count() > 2000, 60.0, "2 s of the run")
    os.killpg(controller.proc.pid, signal.SIGSTOP)
    try:
        wait_until(lambda: (m := listener.newest_measurement()) is not None
                   and m.flags & m.FLAG_LOCKSTEP_TIMEOUT, 30.0, "a lockstep timeout")
        stopped = listener.measurement_count()
        wait_until(lambda: listener.measurement_count() > stopped + 1500, 60.0, "1.5 s of the run without it")
    finally:
        os.killpg(controller.proc.pid, signal.SIGCONT)
    # Until the controller has caught up, recovered and run its law for a while.
    resumed = listener.measurement_count()
    wait_until(lambda: (c := listener.newest_command()) is not None and not c.failsafe
               and c.measurement_sequence > resumed, 120.0, "the controller back in control")
    caught_up = listener.measurement_count()
    wait_until(lambda: listener.measurement_count() > caught_up + 500, 60.0, "0.5 s more")
    assert plant.stop(signal.SIGINT, timeout=30.0) == 0, plant.tail()
    assert "controller lost" in plant.output(), plant.tail()
    listener.close()
    commands, measurements = listener.commands, listener.measurements
    flagged = sorted(k for k, m in measurements.items() if m.flags & m.FLAG_LOCKSTEP_TIMEOUT)
    assert flagged[-1] - flagged[0] > 1000
    assert not commands[flagged[0] - 2].failsafe  # the strategy was in control before the stop
    # The last step the plant went without an answer is followed by the controller's fade-in.
    assert commands[flagged[-1]].failsafe
    check_fade_in(measurements, flagged[-1], commands)
    assert controller.running()


@pytest.mark.slow
def test_a_restarted_controller_fades_in_from_the_failsafe(start_process, listener) -> None:
    first = start_controller(start_process, "mode:=lockstep")
    wait_until(lambda: listener.command_sub.get_publisher_count() >= 1, 30.0, "the controller's publisher")
    plant = start_plant(start_process, "lockstep", "controller_loss_timeout_s:=600.0", "resume_ramp_time_s:=0.0",
                        "duration_s:=5.0", "command_publishers:=2")  # the killed one may linger in discovery
    wait_until(lambda: listener.measurement_count() > 2000, 60.0, "2 s of the run")
    first.stop(signal.SIGKILL)
    second = start_controller(start_process, "mode:=lockstep")
    assert plant.wait(timeout=180) == 0, plant.tail()
    listener.close()
    commands, measurements = listener.commands, listener.measurements
    # The plant timed out on every step until the second controller answered: that controller's
    # first answer is the last measurement flagged so (its previous step had no answer).
    started = max(k for k, m in measurements.items() if m.flags & m.FLAG_LOCKSTEP_TIMEOUT)
    check_fade_in(measurements, started, commands)  # the fail-safe law first, like the plant's own meanwhile
    assert second.running()


@pytest.mark.slow
def test_realtime_sigstop_sigcont_is_an_interrupted_input(start_process, listener) -> None:
    """Real time: the resumed loop finds the sequence far ahead: fail-safe, then back through the transfer."""
    controller = start_controller(start_process, "mode:=realtime")
    wait_until(lambda: listener.command_sub.get_publisher_count() >= 1, 30.0, "the controller's publisher")
    plant = start_plant(start_process, "realtime", "duration_s:=6.0")
    wait_until(lambda: listener.command_count() > 2000, 60.0, "2 s of commands")
    stopped_at = listener.command_count()
    os.killpg(controller.proc.pid, signal.SIGSTOP)
    try:  # the plant's watchdog has applied its own fail-safe, for 1 s of measurements received since the stop
        received = listener.measurement_count()
        wait_until(lambda: listener.measurement_count() > received + 1000, 60.0, "1 s of the run without it")
        assert (m := listener.newest_measurement()).flags & m.FLAG_FAILSAFE_ACTIVE
    finally:
        os.killpg(controller.proc.pid, signal.SIGCONT)
    assert plant.wait(timeout=60) == 0, plant.tail()
    listener.close()
    ordered = listener.commands_in_order()
    # The first command after the resume: one answering a measurement far ahead of the previous one.
    resume = next(i for i in range(stopped_at, len(ordered))
                  if ordered[i].measurement_sequence - ordered[i - 1].measurement_sequence > 100)
    before, resumed = ordered[:resume], ordered[resume:]
    # The first update after the resume answers the newest measurement with the fail-safe law.
    m = listener.measurements[resumed[0].measurement_sequence]
    assert resumed[0].failsafe and resumed[0].force_n == pytest.approx(-FAILSAFE_C * m.deflection_rate_m_s)
    back = next(i for i, c in enumerate(resumed) if not c.failsafe)
    assert back >= RECOVERY - 1  # at least recovery_samples - 1 updates in fail-safe first
    assert any(not c.failsafe for c in before)  # the strategy was in control before
    assert controller.running()


# ============================================================================ row 5: the command-line contract


@pytest.mark.parametrize("case", ["malformed_params", "not_a_mapping", "bomb_params", "unknown_p", "typo_in_file",
                                  "wrong_type", "out_of_range", "dev_zero_controller_file", "bad_controller_file"])
def test_refusals_are_one_line_with_exit_2(start_process, tmp_path: Path, case: str) -> None:
    params = tmp_path / "params.yaml"
    overrides: list[str] = []
    expect: list[str] = []
    if case == "malformed_params":
        params.write_text("controller_node:\n  ros__parameters:\n    force_limit_n: [1.0\n")
        expect = [str(params), "line"]
    elif case == "not_a_mapping":
        params.write_text("- 1\n- 2\n")
        expect = [str(params), "mapping"]
    elif case == "bomb_params":
        params.write_text(billion_laughs())
        expect = [str(params), "MAX_YAML_ALIAS_NODES"]
    elif case == "typo_in_file":
        params.write_text((REPO / "config/nodes/controller/lpv.yaml").read_text().replace(
            "force_limit_n: 3000.0", "force_limt_n: 2000.0"))
        expect = ["force_limt_n", "unknown parameter"]
    else:
        params.write_text((REPO / "config/nodes/controller/lpv.yaml").read_text())
        overrides, expect = {
            "unknown_p": (["bogus:=1.0"], ["'bogus'", "unknown parameter"]),
            "wrong_type": (["force_limit_n:=3000"], ["force_limit_n", "INTEGER"]),
            "out_of_range": (["force_limit_n:=1.0e9"], ["force_limit_n"]),
            "dev_zero_controller_file": (["controller_file:=/dev/zero"], ["/dev/zero", "character device"]),
            "bad_controller_file": ([f"controller_file:={tmp_path / 'none.yaml'}"],
                                    ["parameter 'controller_file'", "none.yaml", "file not found"]),
        }[case]
    argv = ["ros2", "run", "suspension_control", "controller_node", "--ros-args", "--params-file", str(params)]
    for item in overrides:
        argv += ["-p", item]
    proc = start_process(argv, name="controller")
    assert proc.wait(timeout=60) == 2
    out = proc.output().strip()
    assert len(out.splitlines()) == 1 and out.startswith("controller_node: error:"), out
    assert "Traceback" not in out
    for word in expect:
        assert word in out, out
