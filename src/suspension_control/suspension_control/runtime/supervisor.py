"""One controller update with input checks, force bound, fail-safe and bumpless transfer.

:class:`ControllerRuntime` wraps a strategy (see :mod:`.strategies`) and does, every
sample:

1. Input checks. A measurement that is NaN, infinite or out of range
   (``FAULT_INVALID_MEASUREMENT``), stale, i.e. none within the timeout, as told by the
   caller (``FAULT_STALE_MEASUREMENT``), or interrupted, i.e. the caller saw the sequence
   jump or the plant report that it applied its own fail-safe (``FAULT_INPUT_INTERRUPTED``,
   see :mod:`.sequence`), puts the runtime in fail-safe. Sequence irregularities and
   implausible stamps the caller passes on (``FAULT_SEQUENCE``, ``FAULT_IMPLAUSIBLE_STAMP``)
   are reported only.
2. The fail-safe law is the passive damper ``-c_failsafe z_def'``, with the current
   deflection rate when that one is valid, else the last valid one (the best estimate
   left). The strategy is not run in fail-safe.
3. A strategy whose force or state is not finite or beyond its bound
   (``FAULT_STATE_DIVERGED``) is reset and the runtime goes to fail-safe.
4. Recovery: at the ``recovery_samples``-th consecutive good measurement the strategy is
   reset (zero controller state, schedule back at comfort) and takes over again through
   a bumpless transfer.
5. Force bound: the command is clipped to +-``force_limit_n`` (``FAULT_FORCE_SATURATED``
   while clipped); the strategy then conditions its state on the clipped force.

Start: the runtime starts in fail-safe, and the strategy takes over like after a fault,
at the ``recovery_samples``-th good measurement and through the transfer. So a controller
that (re)starts or resumes fades in from the passive law (the one the plant applies by
itself while it has no command) instead of stepping to its full output at once, and its
state only starts from inputs that were seen good for that long.

Bumpless transfer: a change of law at run time (another strategy, controller file or
schedule, or the return from fail-safe) does not switch at once. For ``transfer_time_s``
both laws run and the command is ``F = F_old + w (F_new - F_old)`` with both forces
clipped to the bound and w rising linearly from dt / T to 1. The transfer therefore adds
at most ``|F_new - F_old| dt / T <= 2 force_limit_n dt / T`` to the change of the command
from one sample to the next (60 N for 3000 N, dt = 1 ms, T = 0.1 s) on top of what each
law does by itself. Entering fail-safe is immediate (the strategy's input is unusable).

Plain Python, no ROS. The fault bit values equal the ``FAULT_*`` constants of
``suspension_msgs/msg/ControllerStatus``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from suspension_control.runtime.strategies import PassiveStrategy, Strategy

FAULT_INVALID_MEASUREMENT = 1
FAULT_STALE_MEASUREMENT = 2
FAULT_STATE_DIVERGED = 4
FAULT_FORCE_SATURATED = 8
FAULT_SEQUENCE = 16
FAULT_INPUT_INTERRUPTED = 32
FAULT_IMPLAUSIBLE_STAMP = 64
#: Input faults of the caller that put the runtime in fail-safe (the others are reported only).
FAILSAFE_INPUT_FAULTS = FAULT_INPUT_INTERRUPTED

_FAULT_TEXT = (
    (FAULT_INVALID_MEASUREMENT, "invalid measurement (NaN, infinite or out of range)"),
    (FAULT_STALE_MEASUREMENT, "stale measurement (none within the timeout)"),
    (FAULT_STATE_DIVERGED, "controller state diverged (reset; fail-safe until inputs are good)"),
    (FAULT_FORCE_SATURATED, "force command clipped to the bound"),
    (FAULT_SEQUENCE, "measurement sequence irregular (gap, duplicate, jump or wrap-around)"),
    (FAULT_INPUT_INTERRUPTED, "input interrupted (sequence jump beyond stale_timeout_s, or the plant applied "
                              "its own fail-safe): fail-safe"),
    (FAULT_IMPLAUSIBLE_STAMP, "implausible measurement stamp (negative, or not sequence x sample_time)"),
)


def describe_faults(flags: int) -> str:
    """Human-readable text of the fault bit flags (empty when none)."""
    return "; ".join(text for bit, text in _FAULT_TEXT if flags & bit)


@dataclass(frozen=True)
class RuntimeSettings:
    """Limits and fault handling of :class:`ControllerRuntime` (SI units).

    Attributes
    ----------
    sample_time_s : float
        Update period dt.
    force_limit_n : float
        Force bound of the command, +-.
    failsafe_damping_n_s_m : float
        Damping c of the fail-safe passive law.
    deflection_min_m, deflection_max_m : float
        Travel bounds (min < 0 < max).
    deflection_margin_m : float
        A deflection beyond a travel bound by more than this is out of range.
    max_deflection_rate_m_s, max_sprung_accel_m_s2 : float
        Largest plausible |deflection rate| and |chassis acceleration|.
    recovery_samples : int
        Consecutive good samples before the strategy takes over again.
    transfer_time_s : float
        Duration T of a bumpless transfer (0: switch at once).
    """

    sample_time_s: float = 1e-3
    force_limit_n: float = 3000.0
    failsafe_damping_n_s_m: float = 1500.0
    deflection_min_m: float = -0.09
    deflection_max_m: float = 0.05
    deflection_margin_m: float = 0.02
    max_deflection_rate_m_s: float = 5.0
    max_sprung_accel_m_s2: float = 200.0
    recovery_samples: int = 20
    transfer_time_s: float = 0.1

    def validate(self) -> None:
        """Raise ``ValueError`` naming the field when a setting is invalid."""
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"{name}: must be finite, got {value}")
        for name in ("sample_time_s", "force_limit_n", "max_deflection_rate_m_s", "max_sprung_accel_m_s2"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name}: must be > 0, got {getattr(self, name)}")
        for name in ("failsafe_damping_n_s_m", "deflection_margin_m", "transfer_time_s"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name}: must be >= 0, got {getattr(self, name)}")
        if not self.deflection_min_m < 0.0 < self.deflection_max_m:
            raise ValueError("travel bounds must satisfy deflection_min_m < 0 < deflection_max_m")
        if self.recovery_samples < 1:
            raise ValueError(f"recovery_samples: must be >= 1, got {self.recovery_samples}")


class ControllerRuntime:
    """The supervised controller: one :meth:`step` per sample.

    Parameters
    ----------
    strategy : Strategy
        The strategy in use (see :mod:`.strategies`).
    settings : RuntimeSettings
        Limits and fault handling (validated here).

    Attributes
    ----------
    force_n : float
        Latest command [N].
    failsafe : bool
        True while the fail-safe law is applied.
    fault_flags : int
        Faults of the latest step (``FAULT_*`` bits).
    window_fault_flags : int
        Faults of every step since :meth:`take_window_faults` (for a status report that
        must not miss a fault shorter than its period).
    updates, stale_inputs, invalid_inputs, interrupted_inputs, saturated_updates, failsafe_updates : int
        Counters since start.

    Notes
    -----
    The runtime starts in fail-safe (see the module docstring).
    """

    def __init__(self, strategy: Strategy, settings: RuntimeSettings) -> None:
        settings.validate()
        self.strategy = strategy
        self._apply_settings(settings)
        self._from: Optional[Strategy] = None  # law being faded out
        self._from_limit = settings.force_limit_n
        self._weight = 1.0
        self._pending: Optional[tuple[Strategy, Optional[RuntimeSettings]]] = None
        # Start as after a fault: fail-safe until recovery_samples good samples, then the transfer.
        self._good_samples = 0
        self._diverged = False
        self._last_rate = 0.0
        self.force_n = 0.0
        self.failsafe = True
        self.fault_flags = 0
        self.window_fault_flags = 0
        self.updates = 0
        self.stale_inputs = 0
        self.invalid_inputs = 0
        self.interrupted_inputs = 0
        self.saturated_updates = 0
        self.failsafe_updates = 0

    # --- run-time changes ---------------------------------------------------------
    @property
    def transfer_in_progress(self) -> bool:
        """True while a transfer is requested or under way (a new one is then refused)."""
        return self._pending is not None or self._from is not None

    def request_transfer(self, strategy: Strategy, settings: Optional[RuntimeSettings] = None) -> None:
        """Hand over to ``strategy`` (and ``settings``) at the next step, bumplessly.

        Safe to call from another thread than the one calling :meth:`step`: the new
        strategy is only picked up by :meth:`step`. A strategy with a
        ``take_state_from(old)`` method starts from the old one's state when it can
        (same controllers, new schedule); otherwise it starts reset.

        Raises
        ------
        RuntimeError
            A transfer is already in progress.
        """
        if self.transfer_in_progress:
            raise RuntimeError("a transfer is already in progress")
        if settings is not None:
            settings.validate()
        self._pending = (strategy, settings)

    @property
    def rho(self) -> float:
        """Scheduling parameter of the strategy in use (NaN when none)."""
        return self.strategy.rho

    @property
    def alpha(self) -> list[float]:
        """Vertex weights of the strategy in use (empty when none)."""
        return self.strategy.alpha

    def take_window_faults(self) -> int:
        """The faults seen since the previous call, and start a new window."""
        flags, self.window_fault_flags = self.window_fault_flags, 0
        return flags | self.fault_flags

    @property
    def fault_text(self) -> str:
        """Description of the faults of the latest step."""
        return describe_faults(self.fault_flags)

    # --- the update ---------------------------------------------------------------
    def step(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float,
             stale: bool = False, input_faults: int = 0) -> float:
        """One update; returns the force command [N] (also in :attr:`force_n`).

        Parameters
        ----------
        deflection_m, deflection_rate_m_s, sprung_accel_m_s2 : float
            The measurement used for this update.
        stale : bool
            True when no fresh measurement came within the timeout.
        input_faults : int
            The caller's findings about this measurement: ``FAULT_INPUT_INTERRUPTED``
            (fail-safe), ``FAULT_SEQUENCE`` and ``FAULT_IMPLAUSIBLE_STAMP`` (reported).
        """
        self.updates += 1
        flags = 0
        max_rate, max_accel = self._max_rate, self._max_accel
        rate_ok = -max_rate <= deflection_rate_m_s <= max_rate
        if not (rate_ok and self._low <= deflection_m <= self._high  # comparisons are False for NaN
                and -max_accel <= sprung_accel_m_s2 <= max_accel):
            flags = FAULT_INVALID_MEASUREMENT
            self.invalid_inputs += 1
        if stale:
            flags |= FAULT_STALE_MEASUREMENT
            self.stale_inputs += 1
        if input_faults & FAILSAFE_INPUT_FAULTS:
            flags |= FAULT_INPUT_INTERRUPTED
            self.interrupted_inputs += 1
        if flags:
            self._good_samples = 0
        else:
            self._good_samples += 1
            self._last_rate = deflection_rate_m_s
        if self._diverged and self._good_samples >= self._recovery_samples:
            self._diverged = False

        if self._pending is not None:
            self._take_pending()

        limit = self._limit
        if flags or self._diverged or self._good_samples < self._recovery_samples:
            force = self._failsafe_force(deflection_rate_m_s if (rate_ok and not stale) else self._last_rate)
        else:
            if self.failsafe:  # recovery: fresh strategy, faded in from the fail-safe law
                self.failsafe = False
                self.strategy.reset()
                self._from, self._from_limit, self._weight = self._failsafe_law, limit, 0.0
            requested = self.strategy.compute(deflection_m, deflection_rate_m_s, sprung_accel_m_s2)
            if requested != requested:  # NaN: diverged
                force = self._diverge(deflection_rate_m_s)
            else:
                new = -limit if requested < -limit else (limit if requested > limit else requested)
                force = new
                old_law = self._from
                if old_law is not None:
                    self._weight += self._ramp_step
                    old = old_law.compute(deflection_m, deflection_rate_m_s, sprung_accel_m_s2)
                    if self._weight >= 1.0 or old != old:
                        self._from = None
                    else:
                        old_limit = self._from_limit
                        old = -old_limit if old < -old_limit else (old_limit if old > old_limit else old)
                        old_law.commit(old)
                        force = old + self._weight * (new - old)
                        limit = max(limit, old_limit)  # both terms are within their own bound
                if not self.strategy.commit(new):
                    force = self._diverge(deflection_rate_m_s)
                elif requested != new:
                    flags |= FAULT_FORCE_SATURATED
                    self.saturated_updates += 1

        if force < -limit or force > limit:
            force = -limit if force < -limit else limit
            if not flags & FAULT_FORCE_SATURATED:
                flags |= FAULT_FORCE_SATURATED
                self.saturated_updates += 1
        if self._diverged:
            flags |= FAULT_STATE_DIVERGED
        flags |= input_faults
        if self.failsafe:
            self.failsafe_updates += 1
        self.fault_flags = flags
        self.window_fault_flags |= flags
        self.force_n = force
        return force

    def _take_pending(self) -> None:
        strategy, settings = self._pending
        self._pending = None
        old_strategy, old_limit = self.strategy, self._limit
        if settings is not None:
            self._apply_settings(settings)
        take_state = getattr(strategy, "take_state_from", None)
        if take_state is not None:
            take_state(old_strategy)
        else:
            strategy.reset()
        self.strategy = strategy
        if not self.failsafe:  # in fail-safe it takes over on recovery, through a transfer anyway
            self._from, self._from_limit, self._weight = old_strategy, old_limit, 0.0

    def _apply_settings(self, settings: RuntimeSettings) -> None:
        self.settings = settings
        self._failsafe_law = PassiveStrategy(settings.failsafe_damping_n_s_m)
        self._low = settings.deflection_min_m - settings.deflection_margin_m
        self._high = settings.deflection_max_m + settings.deflection_margin_m
        self._limit = settings.force_limit_n
        self._max_rate = settings.max_deflection_rate_m_s
        self._max_accel = settings.max_sprung_accel_m_s2
        self._recovery_samples = settings.recovery_samples
        self._ramp_step = (settings.sample_time_s / settings.transfer_time_s
                           if settings.transfer_time_s > 0.0 else 1.0)

    def _failsafe_force(self, rate_m_s: float) -> float:
        if not self.failsafe:
            self.failsafe = True
            self._from = None
        return -self.settings.failsafe_damping_n_s_m * rate_m_s

    def _diverge(self, rate_m_s: float) -> float:
        self._diverged = True
        self._good_samples = 0
        self.strategy.reset()
        return self._failsafe_force(rate_m_s)
