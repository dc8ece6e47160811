"""The pacing protocol with several inputs (the full vehicle's four corners, here two), on a fake clock.

Each input has its own command slot: a lockstep step is answered once every input answered;
a timeout gives the fail-safe force to the silent inputs only; the recorder's lag counts each
input's commands; in real time each input has its own watchdog.
"""
from __future__ import annotations

from types import SimpleNamespace
from typing import Optional

import pytest

from quarter_car_sim.actuator import Actuator, ActuatorLimits
from quarter_car_sim.pacing import (LOCKSTEP, REALTIME, Pacer, PacingFailure, PacingSettings, RecorderTracker,
                                    VehicleCorners)
from quarter_car_sim.plant import PlantState

MS = 1_000_000
DAMPING = 1500.0
NAMES = ("front_left", "front_right")


class Clock:
    def __init__(self) -> None:
        self.now = 10**9

    def now_ns(self) -> int:
        return self.now

    def sleep_ns(self, duration_ns: int) -> None:
        self.now += duration_ns


class TwoCornerBackend:
    """Two corners whose deflection rate is 0.001 k at step k (fail-safe force -1.5 k N)."""

    def __init__(self) -> None:
        self.k = 0
        self.forces: list[list[float]] = []

    def _state(self) -> SimpleNamespace:
        corner = PlantState(self.k * 1e-3, 0.0, 1e-3 * self.k, 0.0, 0.0, 0.0, 0.0, 3000.0, True, False)
        return SimpleNamespace(corners=(corner, corner))

    def reset(self) -> SimpleNamespace:
        self.k = 0
        return self._state()

    def step(self, forces_n: list[float]) -> SimpleNamespace:
        self.forces.append(list(forces_n))
        self.k += 1
        return self._state()


class Ports:
    """Input i answers measurement k with force 10 k + i after 0.1 ms, unless ``silent(i, k)``."""

    def __init__(self, clock: Clock, silent=lambda i, k: False, delay_ns: int = 100_000) -> None:
        self.clock, self.silent, self.delay_ns = clock, silent, delay_ns
        self.inbox: list = []
        self.logs: list = []
        self.published: list = []

    def publish(self, k: int, sample) -> None:
        self.published.append((k, sample))
        for i in range(len(NAMES)):
            if not self.silent(i, k):
                self.inbox.append((self.clock.now + self.delay_ns,
                                   SimpleNamespace(measurement_sequence=k, force_n=10.0 * k + i, slot=i)))
        self.inbox.sort(key=lambda item: item[0])

    def wait_for_command(self, timeout_ns: int) -> bool:
        until = self.clock.now + timeout_ns
        if self.inbox and self.inbox[0][0] <= until:
            self.clock.now = max(self.clock.now, self.inbox[0][0])
            return True
        self.clock.now = until
        return False

    def take_command(self):
        if self.inbox and self.inbox[0][0] <= self.clock.now:
            return self.inbox.pop(0)[1]
        return None

    wait_for_progress = take_progress = None

    def serve(self, step: int) -> None:
        pass

    def ok(self) -> bool:
        return True

    def log(self, level: str, text: str) -> None:
        self.logs.append((level, text))


def make(ports_factory=Ports, pacing: str = LOCKSTEP, steps: int = 10, recorder: Optional[RecorderTracker] = None,
         **settings):
    clock = Clock()
    ports = ports_factory(clock)
    backend = TwoCornerBackend()
    actuators = [Actuator(ActuatorLimits(force_bound_n=3000.0, failsafe_damping_n_s_m=DAMPING), 1e-3)
                 for _ in NAMES]
    values = dict(pacing=pacing, dt_ns=MS, dt_s=1e-3, last_sequence=steps, lockstep_timeout_ns=50 * MS,
                  watchdog_timeout_ns=20 * MS, controller_loss_timeout_ns=1000 * MS)
    values.update(settings)
    pacer = Pacer(PacingSettings(**values), VehicleCorners(backend, actuators, NAMES), ports, clock, recorder)
    return pacer, ports, backend, clock


def test_a_step_waits_for_every_input_and_applies_each_its_own_answer():
    pacer, ports, backend, _ = make(steps=10)
    assert pacer.run_lockstep()
    assert backend.forces == [[10.0 * k, 10.0 * k + 1] for k in range(10)]
    assert pacer.counters.timeouts == 0 and pacer.counters.accepted_commands == 2 * 11
    assert [slot.accepted for slot in pacer.commands] == [11, 11]
    # Each published sample carries both corners, neither timed out.
    assert all(not s.lockstep_timeout for _, sample in ports.published[1:] for s in sample.corners)


def test_a_silent_input_gets_the_failsafe_force_and_the_other_its_command():
    pacer, ports, backend, _ = make(lambda clock: Ports(clock, silent=lambda i, k: i == 1 and k == 3), steps=6)
    assert pacer.run_lockstep()
    assert pacer.counters.timeouts == 1
    assert backend.forces[3] == [30.0, pytest.approx(-DAMPING * 3e-3)]   # corner 1: fail-safe at rate 0.003
    k, sample = ports.published[4]
    assert k == 4 and [s.lockstep_timeout for s in sample.corners] == [False, True]
    assert [s.failsafe for s in sample.corners] == [False, True]


def test_a_lost_input_is_named():
    pacer, _, _, _ = make(lambda clock: Ports(clock, silent=lambda i, k: i == 1 and k >= 2), steps=100,
                          controller_loss_timeout_ns=200 * MS)
    with pytest.raises(PacingFailure, match="controller lost.* from front_right; on_controller_loss = stop"):
        pacer.run_lockstep()


def test_a_command_for_an_input_that_does_not_exist_is_unexpected():
    pacer, _, _, _ = make()
    pacer.published_sequence = 0
    pacer.accept(SimpleNamespace(measurement_sequence=0, force_n=1.0, slot=2))
    assert pacer.counters.unexpected_commands == 1 and pacer.counters.accepted_commands == 0


def test_the_recorder_lag_counts_each_inputs_commands():
    tracker = RecorderTracker(["/fl/m", "/fr/m", "/chassis"], ["/fl/c", "/fr/c"])
    pacer, _, _, _ = make(recorder=tracker, recorder_window_steps=5)
    topics = ["/fl/m", "/fr/m", "/chassis", "/fl/c", "/fr/c"]
    tracker.update(SimpleNamespace(topics=topics, messages_written=[10, 10, 9, 10, 4], publishers_matched=[1] * 5,
                                   bag_path="b.mcap", write_errors=0, stopped=False))
    assert tracker.matched and tracker.measurements == 9 and tracker.commands == 4
    pacer.counters.measurements = 10
    pacer.commands[0].accepted, pacer.commands[1].accepted = 10, 10
    assert tracker.lag(pacer.counters, pacer.commands) == 6      # the second input's commands: 10 sent, 4 written
    with pytest.raises(ValueError, match="2 command topics for 3 inputs|command topics"):
        Pacer(pacer.settings, SimpleNamespace(input_names=("a", "b", "c")), None, None,
              RecorderTracker("/m", ["/a", "/b"]))


def test_realtime_each_input_has_its_own_watchdog():
    class LateSecond(Ports):
        """Input 1 stops answering after measurement 5: its watchdog trips, input 0 goes on."""

        def wait_for_command(self, timeout_ns: int) -> bool:  # not used in real time
            raise AssertionError

    pacer, ports, backend, _ = make(lambda clock: LateSecond(clock, silent=lambda i, k: i == 1 and k >= 5,
                                                             delay_ns=0), pacing=REALTIME, steps=60)
    assert pacer.run_realtime()
    assert pacer.counters.watchdog_trips == 1
    assert any("front_right: no command for 0.02 s" in text for _, text in ports.logs)
    assert backend.forces[-1][0] == 10.0 * 59          # input 0's latest answer (measurement 59)
    assert backend.forces[-1][1] == pytest.approx(-DAMPING * 59e-3)   # input 1: fail-safe


def test_a_lost_input_in_failsafe_leaves_the_others_in_lockstep_until_it_answers_again():
    # Input 1 is silent from step 2 to step 1999; the others answer 0.3 ms after each measurement.
    silent = lambda i, k: i == 1 and 2 <= k < 2000   # noqa: E731
    pacer, ports, backend, clock = make(lambda clock: Ports(clock, silent=silent, delay_ns=300_000), steps=3000,
                                        controller_loss_timeout_ns=200 * MS, stop_on_controller_loss=False)
    start_ns = clock.now
    assert pacer.run_lockstep()
    c = pacer.counters
    assert c.controller_losses == 1
    # Only the wait for the loss costs time (four 50 ms timeouts); then each step waits 0.3 ms for input 0.
    assert clock.now - start_ns < 250 * MS + 3001 * 300_000 + 10 * MS
    assert c.timeouts == 4
    # While input 1 is lost, input 0 gets its own answers and input 1 the fail-safe force.
    for k in (100, 250):
        assert backend.forces[k][0] == 10.0 * k and backend.forces[k][1] == pytest.approx(-DAMPING * k * 1e-3)
    # From its first answer it is waited for again: both corners get their commands (at the bound,
    # +3000 N; the fail-safe force would be -3000 N).
    assert backend.forces[2500] == [3000.0, 3000.0]
    logs = [text for level, text in ports.logs]
    assert any("controller lost" in t and "from front_right" in t and "in lockstep with the others" in t for t in logs)
    assert sum("answers are back from front_right at step 2000" in t for t in logs) == 1
