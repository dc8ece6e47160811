"""Control strategies at run time: passive, skyhook, LTI and LPV H-infinity, and the semi-active laws.

Every strategy has the same small interface, used by
:class:`suspension_control.runtime.supervisor.ControllerRuntime`:

``compute(deflection_m, deflection_rate_m_s, sprung_accel_m_s2) -> force_n``
    The force it asks for this sample (before the force bound) [N]; NaN when its
    state has diverged.
``commit(applied_force_n) -> bool``
    Advance its state knowing the force actually applied (after the bound); False
    when the state is no longer finite.
``reset()``
    Back to the initial state (after a fault, or when it takes over).
``rho``, ``alpha``
    Scheduling parameter (NaN when none) and vertex weights (empty when none) of the
    latest ``compute``.

Sign convention: the force acts between chassis and wheel, positive pushes the chassis
up and the wheel down; a damper gives ``-c z_def'``. Plain Python + numpy, no ROS.

Semi-active strategies (:class:`SemiActiveStrategy`: ``semi_clipped``, ``semi_skyhook_two_state``,
``semi_skyhook_continuous``, ``semi_add``, ``semi_sh_add``) set a controllable damper
(:class:`~suspension_core.damper.DamperMap`) instead of asking for a force: each sample they
choose its ``level`` (0 softest .. 1 hardest) and ``compute`` returns the force that level
gives at the present rate, ``u(level, z_def')``, always dissipative and inside the map. What
the node sends (the expected force, and the damping or current the map's ``command`` says,
also after the supervisor's fail-safe or transfer) is :func:`semi_active_command`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import Callable, Optional, Union

import numpy as np

from suspension_control.runtime.blended_controller import BlendedController, choose_anti_windup
from suspension_control.runtime.scheduling import DeflectionScheduler
from suspension_core.controller_file import VertexControllerSet
from suspension_core.damper import DamperMap
from suspension_core.fields import MappingFields
from suspension_core.yaml_io import load_yaml_block
from suspension_core.polytope import polytope_weights


class PassiveStrategy:
    """The actuator reproduces the reference damper: ``u = -F_c(z_def')``.

    Parameters
    ----------
    damping_n_s_m : float
        Linear damping c [N s/m], used when ``damper_force_n`` is None.
    damper_force_n : callable, optional
        Nonlinear damper curve F_c(rate) [N] (``load_suspension_tables(path).damper_force_n``,
        positive for a positive rate, i.e. it opposes the motion when subtracted).
    """

    name = "passive"

    def __init__(self, damping_n_s_m: float, damper_force_n: Optional[Callable[[float], float]] = None) -> None:
        if not (math.isfinite(damping_n_s_m) and damping_n_s_m >= 0.0):
            raise ValueError(f"damping_n_s_m must be finite and >= 0, got {damping_n_s_m}")
        self.damping_n_s_m = float(damping_n_s_m)
        self.damper_force_n = damper_force_n
        self.rho = math.nan
        self.alpha: list[float] = []

    def compute(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        if self.damper_force_n is not None:
            return -float(self.damper_force_n(deflection_rate_m_s))
        return -self.damping_n_s_m * deflection_rate_m_s

    def commit(self, applied_force_n: float) -> bool:
        return True

    def reset(self) -> None:
        pass


class LeakyIntegrator:
    """Chassis absolute velocity estimated from its measured acceleration.

    ``v[k+1] = v[k] + dt (a[k] - v[k] / tau)``: an integrator that forgets with time
    constant ``tau``, i.e. the integral high-passed at ``1 / (2 pi tau)``. A pure
    integrator would drift with any accelerometer bias; this one settles at
    ``tau * bias``. At frequency f the estimate is the true velocity times
    ``j w tau / (1 + j w tau)`` (w = 2 pi f): with tau = 1 s, 0.988 and +9 degrees at 1 Hz
    (the body mode), closer still above.

    Parameters
    ----------
    time_constant_s : float
        tau [s], > 0.
    sample_time_s : float
        dt [s], > 0.
    """

    def __init__(self, time_constant_s: float, sample_time_s: float) -> None:
        if not (time_constant_s > 0.0 and sample_time_s > 0.0):
            raise ValueError("time_constant_s and sample_time_s must be > 0")
        self.sample_time_s = sample_time_s
        self._leak = 1.0 - sample_time_s / time_constant_s if time_constant_s > sample_time_s else 0.0
        self.velocity_m_s = 0.0

    def update(self, accel_m_s2: float) -> float:
        """Advance one sample; return the velocity estimate for this sample [m/s]."""
        velocity = self.velocity_m_s
        self.velocity_m_s = self._leak * velocity + self.sample_time_s * accel_m_s2
        return velocity

    def reset(self) -> None:
        self.velocity_m_s = 0.0


class SkyhookStrategy:
    """Skyhook damping with the chassis velocity estimated by :class:`LeakyIntegrator`.

    Parameters
    ----------
    law : callable
        ``law(sprung_velocity_m_s, deflection_rate_m_s) -> force_n``: the skyhook law
        with its tuned parameters bound (:func:`suspension_core.skyhook.skyhook_force`).
    estimator : LeakyIntegrator
        The chassis velocity estimator.
    """

    name = "skyhook"

    def __init__(self, law: Callable[[float, float], float], estimator: LeakyIntegrator) -> None:
        self.law = law
        self.estimator = estimator
        self.rho = math.nan
        self.alpha: list[float] = []

    def compute(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        velocity = self.estimator.update(sprung_accel_m_s2)
        return float(self.law(velocity, deflection_rate_m_s))

    def commit(self, applied_force_n: float) -> bool:
        return True

    def reset(self) -> None:
        self.estimator.reset()


class HinfStrategy:
    """H-infinity law ``u = u_hinf(rho) - c0 z_def'`` from a vertex-controller set.

    One vertex (no scheduling parameter): the LTI controller. Two vertices over one
    parameter (rho1, or e.g. theta with rho1 and rho2 linear in it): the LPV controller
    scheduled by a :class:`DeflectionScheduler`, whose value is that parameter.

    The controller's inputs are the measurements its file names (``inputs``), passed in
    that order: ``deflection_m`` and/or ``sprung_accel_m_s2`` of :meth:`compute`. The
    schedule and the ``-c0 z_def'`` term always use the measured deflection and rate.

    Parameters
    ----------
    vertex_set : VertexControllerSet
        The controllers.
    scheduler : DeflectionScheduler or None
        Required for a scheduled set, must be None for an LTI set.
    anti_windup : str
        ``"auto"``, ``"conditioned"``, ``"observer"`` or ``"none"`` (see
        :mod:`.blended_controller`); resolved with :func:`choose_anti_windup`, the
        resulting mode and its reason in :attr:`anti_windup_note`.
    divergence_force_n : float
        |C x| (the output's part from the state) above which the state is considered
        diverged [N].
    """

    #: The measurements :meth:`compute` receives, by controller-input name
    #: (``suspension_core.linear_models.CONTROLLER_INPUTS``), in this order.
    MEASURED_INPUTS: tuple[str, ...] = ("deflection_m", "sprung_accel_m_s2")

    def __init__(self, vertex_set: VertexControllerSet, scheduler: Optional[DeflectionScheduler], anti_windup: str,
                 divergence_force_n: float) -> None:
        inputs = tuple(vertex_set.inputs)
        missing = [name for name in inputs if name not in self.MEASURED_INPUTS]
        if missing or not inputs:
            raise ValueError(f"the runtime does not measure the controller inputs {missing or inputs} "
                             f"(it measures {', '.join(self.MEASURED_INPUTS)})")
        # How compute() hands the measurements to the controller: the deflection alone as a
        # float (the fast path, version-1 files), else a tuple in the file's input order.
        self._deflection_only = inputs == ("deflection_m",)
        indices = tuple(self.MEASURED_INPUTS.index(name) for name in inputs)
        self._pick = None if indices == tuple(range(len(self.MEASURED_INPUTS))) else itemgetter(*indices)
        n_params = len(vertex_set.parameter_names)
        if n_params == 0:
            if scheduler is not None:
                raise ValueError("an LTI controller (no scheduling parameter) takes no scheduler")
        elif n_params != 1:
            raise ValueError(f"the runtime schedules one parameter, the file has parameters {vertex_set.parameter_names}")
        elif scheduler is None:
            raise ValueError("an LPV controller needs a scheduler")
        self.name = "lti" if n_params == 0 else "lpv"
        self.vertex_set = vertex_set
        self.scheduler = scheduler
        mode, gains, self.anti_windup_note = choose_anti_windup(vertex_set, anti_windup)
        self.controller = BlendedController(vertex_set, mode, gains)
        self.c0_n_s_per_m = float(vertex_set.c0_n_s_per_m)
        self.divergence_force_n = float(divergence_force_n)
        self.rho = math.nan
        if n_params:
            bounds = np.asarray(vertex_set.bounds, dtype=float).reshape(1, 2)
            low, high = float(bounds[0, 0]), float(bounds[0, 1])
            if scheduler.settings.rho_min < low or scheduler.settings.rho_max > high:
                raise ValueError(f"schedule range [{scheduler.settings.rho_min}, {scheduler.settings.rho_max}] "
                                 f"is outside the controller's {vertex_set.parameter_names[0]} bounds [{low}, {high}]")
            # The polytope weights (suspension_core.polytope.polytope_weights, their one
            # home) are affine in rho for one parameter, so their values at the two bounds
            # give them exactly: w(rho) = w(low) + (rho - low) (w(high) - w(low)) / (high - low).
            # The update evaluates that form from scalars, with no call and no
            # comprehension: polytope_weights itself costs about 12 us per update, each
            # Python call about 1 us with the cold caches of the 1 kHz loop.
            alpha_low = polytope_weights(np.array([low]), bounds)
            alpha_slope = (polytope_weights(np.array([high]), bounds) - alpha_low) / (high - low)
            if alpha_low.size != 2:
                raise ValueError(f"one scheduling parameter means 2 vertices, the file has {alpha_low.size}")
            (self._low0, self._low1), (self._slope0, self._slope1) = alpha_low.tolist(), alpha_slope.tolist()
            self._rho_low = low
        #: Vertex weights of the latest update (before the first: those of the schedule's start, comfort).
        self.alpha: list[float] = [1.0] * self.controller.n_vertices
        if n_params:
            self.rho = scheduler.rho
            self.alpha = self.alpha_of(self.rho)
        self._output = self.controller.output  # bound once, not per update
        self._commit = self.controller.commit
        self._rate = 0.0
        self._requested = 0.0

    def alpha_of(self, rho: float) -> list[float]:
        """Vertex weights at ``rho``: :func:`~suspension_core.polytope.polytope_weights` of the file's bounds."""
        return polytope_weights(np.array([rho], dtype=float), self.vertex_set.bounds).tolist()

    def compute(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        if self.scheduler is not None:
            rho = self.scheduler.update(deflection_m, deflection_rate_m_s)
            self.rho = rho
            t = rho - self._rho_low  # polytope_weights in its affine form (see __init__)
            self.alpha = alpha = [self._low0 + self._slope0 * t, self._low1 + self._slope1 * t]
        else:
            alpha = self.alpha
        if self._deflection_only:
            u_hinf = self._output(alpha, deflection_m)
        else:  # the acceleration of this sample results from the force applied over the previous one
            measured = (deflection_m, sprung_accel_m_s2)
            pick = self._pick
            u_hinf = self._output(alpha, measured if pick is None else pick(measured))
        # The state's part C x, not D y: a stiff controller may legitimately ask for a large
        # D y near an end stop (D ~ 3.6e5 N/m for the road-holding design).
        if not abs(self.controller.state_output) <= self.divergence_force_n or u_hinf != u_hinf:
            return math.nan
        self._rate = deflection_rate_m_s
        self._requested = u_hinf
        return u_hinf - self.c0_n_s_per_m * deflection_rate_m_s

    def commit(self, applied_force_n: float) -> bool:
        return self._commit(applied_force_n + self.c0_n_s_per_m * self._rate, self._requested)

    def reset(self) -> None:
        self.controller.reset()
        if self.scheduler is not None:
            self.scheduler.reset()

    def take_state_from(self, other: Strategy) -> None:
        """Start from ``other``'s controller state (and rho) when it runs the same controllers.

        Used on a change of schedule parameters: the law then changes only by its
        schedule. Otherwise (other controllers, other strategy) start reset.
        """
        self.reset()
        if isinstance(other, HinfStrategy) and other.vertex_set.design_hash == self.vertex_set.design_hash \
                and other.controller.order == self.controller.order \
                and other.controller.n_vertices == self.controller.n_vertices:
            self.controller.set_state(other.controller.state)
            if self.scheduler is not None and other.scheduler is not None:
                self.scheduler.reset(other.scheduler.rho)


#: The top-level block of the semi-active gains file (``config/controllers/semi_active.yaml``).
SEMI_ACTIVE_BLOCK = "semi_active"


@dataclass(frozen=True)
class SemiActiveGains:
    """The tuned gains of the semi-active laws (``config/controllers/semi_active.yaml``).

    Attributes
    ----------
    c_sky_n_s_m : float
        Continuous Skyhook: the sky damping c_sky [N s/m] (>= 0).
    alpha_s : float
        Mixed Skyhook-ADD: the frequency selector alpha [s] (> 0; crossover ``1 / (2 pi alpha)``).
    """

    c_sky_n_s_m: float
    alpha_s: float


def load_semi_active_gains(path: str | Path) -> SemiActiveGains:
    """Read the ``semi_active:`` block (ConfigError naming the file and field)."""
    f = MappingFields(load_yaml_block(path, SEMI_ACTIVE_BLOCK), path, SEMI_ACTIVE_BLOCK)
    gains = SemiActiveGains(c_sky_n_s_m=f.number("c_sky_n_s_m", minimum=0.0),
                            alpha_s=f.number("alpha_s", positive=True))
    f.finish()
    return gains


class SemiActiveStrategy:
    """A law that sets a semi-active damper: each sample a ``level`` of its map, hence the force it expects.

    Subclasses give :meth:`choose_level`; :meth:`compute` returns ``damper.force_n(level, z_def')``
    (dissipative and inside the map by construction). The damper's first-order response is
    the plant's: the expected force is that of the commanded level.

    Parameters
    ----------
    damper : DamperMap
        The damper the controller sets (the plant's ``damper_file``).

    Attributes
    ----------
    level : float
        The setting of the latest :meth:`compute` (0 softest .. 1 hardest).
    force_n : float
        The force it expects of that setting at the rate of that sample [N].
    """

    name = "semi_active"
    #: No scheduling parameter, no vertex weights (a scheduled law overrides them).
    rho: float = math.nan
    alpha: list[float] = []

    def __init__(self, damper: DamperMap) -> None:
        self.damper = damper
        self.level = 0.0
        self.force_n = 0.0

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        """The damper's setting for this sample, in [0, 1]."""
        raise NotImplementedError

    def compute(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        level = self.choose_level(deflection_m, deflection_rate_m_s, sprung_accel_m_s2)
        if level != level:  # NaN: the law's state diverged (semi_clipped)
            return math.nan
        self.level = level
        self.force_n = force = self.damper.force_n(level, deflection_rate_m_s)
        return force

    def commit(self, applied_force_n: float) -> bool:
        return True

    def reset(self) -> None:
        self.level = 0.0
        self.force_n = 0.0


class SemiClippedStrategy(SemiActiveStrategy):
    """An H-infinity (LTI or LPV) force request projected on the damper: ``level_for_force(u, z_def')``.

    The H-infinity state is conditioned on the force the damper gives (``commit``), the
    projection acting as the saturation its anti-windup handles.

    Parameters
    ----------
    hinf : HinfStrategy
        The H-infinity law (its file, schedule and anti-windup).
    damper : DamperMap
    """

    name = "semi_clipped"

    def __init__(self, hinf: HinfStrategy, damper: DamperMap) -> None:
        super().__init__(damper)
        self.hinf = hinf
        self.requested_force_n = 0.0

    @property
    def rho(self) -> float:  # type: ignore[override]
        """The H-infinity law's scheduling parameter (NaN for an LTI file)."""
        return self.hinf.rho

    @property
    def alpha(self) -> list[float]:  # type: ignore[override]
        """The H-infinity law's vertex weights."""
        return self.hinf.alpha

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        requested = self.hinf.compute(deflection_m, deflection_rate_m_s, sprung_accel_m_s2)
        self.requested_force_n = requested
        return self.damper.level_for_force(requested, deflection_rate_m_s) if requested == requested else math.nan

    def commit(self, applied_force_n: float) -> bool:
        return self.hinf.commit(applied_force_n)

    def reset(self) -> None:
        super().reset()
        self.hinf.reset()


class SemiLpvStrategy(SemiClippedStrategy):
    """The semi-active LPV: an LPV law scheduled on the damper's saturation, its request projected on the damper.

    The law's scheduler is a :class:`~suspension_control.runtime.scheduling.SaturationScheduler`:
    each request is recorded with the deflection rate it was made at, and the next sample's
    scheduling parameter moves toward how far the damper fell short of it (docs/design.md,
    "Semi-active LPV"; config/controllers/semi_lpv.yaml).
    """

    name = "semi_lpv"

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        level = super().choose_level(deflection_m, deflection_rate_m_s, sprung_accel_m_s2)
        if self.requested_force_n == self.requested_force_n:  # NaN: diverged, nothing to record
            self.hinf.scheduler.record_request(self.requested_force_n, deflection_rate_m_s)
        return level


class _ChassisVelocityLaw(SemiActiveStrategy):
    """A semi-active law reading the chassis velocity z_s' from a :class:`LeakyIntegrator` (as Skyhook does)."""

    def __init__(self, damper: DamperMap, estimator: LeakyIntegrator) -> None:
        super().__init__(damper)
        self.estimator = estimator

    def reset(self) -> None:
        super().reset()
        self.estimator.reset()


class SemiSkyhookTwoStateStrategy(_ChassisVelocityLaw):
    """Two-state Skyhook: the hardest setting when ``z_s' z_def' > 0`` (the damper can then pull the chassis
    toward the sky's force ``-c_sky z_s'``), else the softest."""

    name = "semi_skyhook_two_state"

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        return 1.0 if self.estimator.update(sprung_accel_m_s2) * deflection_rate_m_s > 0.0 else 0.0


class SemiSkyhookContinuousStrategy(_ChassisVelocityLaw):
    """Continuous Skyhook: the sky's force ``-c_sky z_s'`` projected on the map
    (the linear map's ``c = c_sky z_s' / z_def'`` clipped to ``[c_min, c_max]``).

    Parameters
    ----------
    damper : DamperMap
    estimator : LeakyIntegrator
    c_sky_n_s_m : float
        Skyhook damping c_sky [N s/m], >= 0.
    """

    name = "semi_skyhook_continuous"

    def __init__(self, damper: DamperMap, estimator: LeakyIntegrator, c_sky_n_s_m: float) -> None:
        if not (math.isfinite(c_sky_n_s_m) and c_sky_n_s_m >= 0.0):
            raise ValueError(f"c_sky_n_s_m must be finite and >= 0, got {c_sky_n_s_m}")
        super().__init__(damper, estimator)
        self.c_sky_n_s_m = float(c_sky_n_s_m)

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        sky_force = -self.c_sky_n_s_m * self.estimator.update(sprung_accel_m_s2)
        return self.damper.level_for_force(sky_force, deflection_rate_m_s)


class SemiAddStrategy(SemiActiveStrategy):
    """Acceleration-driven damper (ADD): the hardest setting when ``z_s'' z_def' > 0``, else the softest.

    The damper's force ``-c z_def'`` then opposes the chassis acceleration whenever it can
    (Savaresi, Silani, Bittanti, ASME J. Dyn. Sys. Meas. Control 127(2) 2005).
    """

    name = "semi_add"

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        return 1.0 if sprung_accel_m_s2 * deflection_rate_m_s > 0.0 else 0.0


class SemiShAddStrategy(_ChassisVelocityLaw):
    """Mixed Skyhook-ADD: the Skyhook rule where ``z_s'^2 - alpha^2 z_s''^2 > 0`` (slow motion), else ADD.

    For a chassis oscillating at ``w`` the test reads ``w < 1 / alpha``: Skyhook below the
    crossover frequency ``1 / (2 pi alpha)``, ADD above (Savaresi and Spelta, ASME J. Dyn.
    Sys. Meas. Control 129(4) 2007). Two states: the hardest or the softest setting.

    Parameters
    ----------
    damper : DamperMap
    estimator : LeakyIntegrator
    alpha_s : float
        The frequency selector alpha [s], > 0.
    """

    name = "semi_sh_add"

    def __init__(self, damper: DamperMap, estimator: LeakyIntegrator, alpha_s: float) -> None:
        if not (math.isfinite(alpha_s) and alpha_s > 0.0):
            raise ValueError(f"alpha_s must be finite and > 0, got {alpha_s}")
        super().__init__(damper, estimator)
        self.alpha_s = float(alpha_s)

    def choose_level(self, deflection_m: float, deflection_rate_m_s: float, sprung_accel_m_s2: float) -> float:
        velocity = self.estimator.update(sprung_accel_m_s2)
        scaled_accel = self.alpha_s * sprung_accel_m_s2
        driver = velocity if velocity * velocity > scaled_accel * scaled_accel else sprung_accel_m_s2
        return 1.0 if driver * deflection_rate_m_s > 0.0 else 0.0


def semi_active_command(strategy: object, force_n: float, deflection_rate_m_s: float, failsafe: bool,
                        failsafe_damping_n_s_m: float) -> tuple[float, float, float]:
    """What a ForceCommand carries: ``(force_n, damping_n_s_m, damper_current_a)``.

    For a strategy that is no :class:`SemiActiveStrategy` (no ``damper``): the force as is and
    NaN for both damper fields. For a semi-active one, the damper's setting:

    - the strategy's own level when ``force_n`` is its expected force (no fail-safe, no
      transfer, no bound);
    - in fail-safe, the setting nearest the passive damping ``failsafe_damping_n_s_m``
      (:meth:`~suspension_core.damper.DamperMap.passive_level`: one level whatever the rate,
      the plant's own fail-safe);
    - otherwise (a transfer's blend, the force bound) ``force_n`` projected on the map.

    The force returned is then ``u(level, z_def')`` of the map, the command's damping
    (``damping_for_level``) or current (``current_for_level``) as the map's ``command`` says,
    the other NaN. A non-finite rate (an invalid measurement, in fail-safe) keeps ``force_n``
    (the supervisor's fail-safe force on the last valid rate) and sets the level at rate 0.
    Any semi-active strategy (``semi_lpv`` too) gets its command here by having ``damper``,
    ``level`` and ``force_n`` attributes.
    """
    damper = getattr(strategy, "damper", None)
    if damper is None:
        return force_n, math.nan, math.nan
    rate = deflection_rate_m_s if math.isfinite(deflection_rate_m_s) else 0.0
    if failsafe:  # the plant's own fail-safe setting: one level, whatever the rate
        level = damper.passive_level(failsafe_damping_n_s_m)
    elif force_n == strategy.force_n:
        level = strategy.level
    else:
        level = damper.level_for_force(force_n, rate)
    if rate == deflection_rate_m_s:
        force_n = damper.force_n(level, rate)
    if damper.command == "current":
        return force_n, math.nan, damper.current_for_level(level)
    return force_n, damper.damping_for_level(level, rate), math.nan


#: Any of the strategies (the interface of the module docstring).
Strategy = Union[PassiveStrategy, SkyhookStrategy, HinfStrategy, SemiActiveStrategy]
