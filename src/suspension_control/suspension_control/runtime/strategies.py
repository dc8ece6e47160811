"""Control strategies at run time: passive, skyhook, LTI and LPV H-infinity.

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
"""
from __future__ import annotations

import math
from operator import itemgetter
from typing import Callable, Optional, Union

import numpy as np

from suspension_control.runtime.blended_controller import BlendedController, choose_anti_windup
from suspension_control.runtime.scheduling import DeflectionScheduler
from suspension_core.controller_file import VertexControllerSet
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


#: Any of the strategies (the interface of the module docstring).
Strategy = Union[PassiveStrategy, SkyhookStrategy, HinfStrategy]
