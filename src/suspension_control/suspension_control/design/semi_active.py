"""Semi-active laws on the criterion: a closed-loop simulation, equivalent gains, and the tuning of c_sky and alpha.

A semi-active law is nonlinear, so the criterion of docs/method.md Section 2 is taken, as
Savaresi et al. evaluate semi-active laws, on equivalent gains: the car is driven by a
white-noise road height ``z_r`` (flat spectrum, the criterion's own weighting of every
frequency), and the "transfer" of each output is the ratio of its spectrum to the road's,

    |x / z_r|^2 (f) := S_x(f) / S_zr(f),     I_{f1->f2}(x) = sqrt( integral_{f1}^{f2} S_x / S_zr df ),

both spectra estimated by Welch's method on the same segments. For a linear loop this is
its frequency response, so the passive car simulated through a "semi-active" damper whose
map is ``c_min = c_max = c`` gives the passive criterion terms (checked by the tests).

The simulation (:func:`simulate`) is the linear quarter car (``quarter_car(vehicle, 0)``,
inputs ``[z_r, u]``) discretized at the controller's sample time with a zero-order hold,
the runtime's :class:`~suspension_control.runtime.supervisor.ControllerRuntime` around the
strategy the controller node would build from the same parameters, and the damper as its
actuator: the command's damping or current (:func:`~suspension_control.runtime.strategies.
semi_active_command`) sets the level, which follows it with the map's first-order response
time, and the force over the step is ``u(level, z_def')`` at the sampled rate. As on the
graph, the measurement of step k carries the chassis acceleration of the force applied
over step k - 1 (the recorded z_s'' is that of the force of step k, as the continuous car's
at the start of the step). The laws with a linear map are positively homogeneous (the settings
depend on signs and ratios only), so the road's amplitude does not change their gains.

The tuning (:func:`tune`) sweeps c_sky of ``semi_skyhook_continuous`` and alpha of
``semi_sh_add`` on one road and keeps the least ``J_v`` with the terms normalized by the
passive car's (so the passive car's ``J_v`` is ``sum(v)``, 22 for both reference weightings,
and every law of the comparison is on the same scale)::

    python -m suspension_control.design.semi_active --output config/controllers/semi_active.yaml

writes the tuned gains, with the criterion terms of every semi-active strategy and of the
passive car of that run in its comments. Plain Python + numpy/scipy, no ROS.
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
import scipy.signal

from suspension_control.runtime.configuration import build_controller
from suspension_control.runtime.strategies import SEMI_ACTIVE_BLOCK, semi_active_command
from suspension_control.runtime.supervisor import ControllerRuntime, RuntimeSettings
from suspension_core.cli import print_error, write_text_atomically
from suspension_core.damper import DamperMap, DamperValve
from suspension_core.discretize import discretize
from suspension_core.errors import ConfigError
from suspension_core.linear_models import OUTPUT_NAMES, quarter_car
from suspension_core.vehicle import VehicleParameters

from .criterion import TERM_NAMES, TERMS, V_COMFORT, passive_terms

PROGRAM = "semi_active_tuning"
#: Welch segment [s]: 0.1 Hz resolution, well inside the car's resonances (> 0.3 Hz wide).
SEGMENT_S = 10.0
#: Simulated time before the record [s]: the start-up fail-safe, the transfer and the estimator's transient.
WARMUP_S = 5.0
#: Road height band [Hz]: flat over every criterion band (up to 30 Hz), none above.
ROAD_BAND_HZ = (0.0, 40.0)
#: Road height RMS [m]: deflection rates of about 0.1 m/s, deflections within the travel.
ROAD_RMS_M = 0.005
#: The comparison of :func:`compare` (strategy name -> the parameters beside it).
COMPARED: dict[str, dict[str, Any]] = {
    "semi_clipped": {"controller_file": "config/controllers/lti_comfort.yaml"},
    "semi_lpv": {"controller_file": "config/controllers/semi_lpv.yaml", "rho_min": 0.0, "rho_max": 1.0},
    "semi_skyhook_two_state": {},
    "semi_skyhook_continuous": {},
    "semi_add": {},
    "semi_sh_add": {},
}
#: The default tuning grids: c_sky [N s/m], and alpha [s] as the crossover frequency 1 / (2 pi alpha) [Hz].
C_SKY_GRID_N_S_M = tuple(float(c) for c in np.geomspace(500.0, 64000.0, 15))
ALPHA_GRID_S = tuple(float(1.0 / (2.0 * math.pi * f)) for f in np.geomspace(0.5, 32.0, 13))


def white_road_m(duration_s: float, sample_time_s: float, seed: int, rms_m: float = ROAD_RMS_M,
                 band_hz: tuple[float, float] = ROAD_BAND_HZ) -> np.ndarray:
    """A road height with a flat spectrum over ``band_hz`` (random phases, seeded) and RMS ``rms_m`` [m]."""
    count = int(round(duration_s / sample_time_s))
    spectrum = np.fft.rfft(np.random.default_rng(seed).standard_normal(count))
    f = np.fft.rfftfreq(count, sample_time_s)
    spectrum[(f <= band_hz[0]) | (f > band_hz[1])] = 0.0
    road = np.fft.irfft(spectrum, count)
    return road * (rms_m / float(np.sqrt(np.mean(road ** 2))))


@dataclass
class Simulation:
    """A closed-loop run of :func:`simulate` (arrays per sample of the record).

    Attributes
    ----------
    road_m : numpy.ndarray
        z_r.
    outputs : dict of numpy.ndarray
        ``z_s``, ``z_def``, ``z_s_acc``, ``z_us`` (:data:`~suspension_core.linear_models.OUTPUT_NAMES`).
    rate_m_s, force_n, expected_force_n, level : numpy.ndarray
        z_def', the force applied over the step, the force the command expected, the damper's level.
    failsafe_updates : int
        Updates in fail-safe during the record (0 when the law ran throughout).
    sample_time_s : float
    """

    road_m: np.ndarray
    outputs: dict
    rate_m_s: np.ndarray
    force_n: np.ndarray
    expected_force_n: np.ndarray
    level: np.ndarray
    failsafe_updates: int
    sample_time_s: float


def simulation_settings(settings: RuntimeSettings) -> RuntimeSettings:
    """The node's settings with the input checks and the bound opened: the linear car has no travel ends."""
    return dataclasses.replace(settings, force_limit_n=1e6, deflection_margin_m=1e3, max_deflection_rate_m_s=1e3,
                               max_sprung_accel_m_s2=1e6)


def simulate(vehicle: VehicleParameters, strategy: Any, settings: RuntimeSettings, damper: Optional[DamperMap],
             road_m: np.ndarray, warmup_samples: int = 0) -> Simulation:
    """The linear quarter car at ``settings.sample_time_s`` (zero-order hold) closed by the runtime.

    Parameters
    ----------
    vehicle : VehicleParameters
    strategy : Strategy
        A runtime strategy (fresh).
    settings : RuntimeSettings
        The runtime's settings (:func:`simulation_settings` for a linear car).
    damper : DamperMap or None
        The actuator: the damper the command sets (None: the ideal force actuator).
    road_m : numpy.ndarray
        z_r per sample [m].
    warmup_samples : int
        Samples simulated before the record starts.
    """
    dt = settings.sample_time_s
    car = discretize(quarter_car(vehicle, 0.0), dt, "zoh")
    ad, bd = car.A.tolist(), car.B.tolist()
    c_rows, d_rows = car.C.tolist(), car.D.tolist()
    runtime = ControllerRuntime(strategy, settings)
    failsafe_c = settings.failsafe_damping_n_s_m
    # The plant's valve: the command read as a level, its first-order response, the force at the step's rate.
    valve = DamperValve(damper, dt, damper.passive_level(failsafe_c)) if damper is not None else None
    count = len(road_m)
    record = np.empty((count, 8))
    x0 = x1 = x2 = x3 = 0.0
    applied = 0.0
    level = valve.level if valve is not None else math.nan
    failsafe_updates = 0
    acc_row, acc_d = c_rows[2], d_rows[2]
    for k, zr in enumerate(road_m.tolist()):
        rate = x1 - x3
        deflection = x0 - x2
        accel = (acc_row[0] * x0 + acc_row[1] * x1 + acc_row[2] * x2 + acc_row[3] * x3
                 + acc_d[0] * zr + acc_d[1] * applied)
        record[k, :5] = (x0, deflection, accel, x2, rate)
        previous = applied
        force = runtime.step(deflection, rate, accel)
        expected, damping, current = semi_active_command(runtime.strategy, force, rate, runtime.failsafe, failsafe_c)
        if valve is None or (damping != damping and current != current):
            applied = expected  # the ideal actuator
        else:
            applied = valve.advance(valve.commanded_level(expected, damping, current, rate)[0], rate)
            level = valve.level
        # The output: the chassis acceleration under the force of this step (the continuous car's at t_k+).
        record[k, 2] = accel + acc_d[1] * (applied - previous)
        record[k, 5:] = (applied, expected, level)
        if k >= warmup_samples and runtime.failsafe:
            failsafe_updates += 1
        x0, x1, x2, x3 = (row[0] * x0 + row[1] * x1 + row[2] * x2 + row[3] * x3 + b[0] * zr + b[1] * applied
                          for row, b in zip(ad, bd))
    record = record[warmup_samples:]
    outputs = {name: record[:, i] for i, name in enumerate(OUTPUT_NAMES)}
    return Simulation(road_m=np.asarray(road_m, dtype=float)[warmup_samples:], outputs=outputs,
                      rate_m_s=record[:, 4], force_n=record[:, 5], expected_force_n=record[:, 6], level=record[:, 7],
                      failsafe_updates=failsafe_updates, sample_time_s=dt)


def equivalent_terms(run: Simulation, segment_s: float = SEGMENT_S) -> np.ndarray:
    """The four criterion terms (order of :data:`~.criterion.TERMS`) from the spectra ``S_x / S_zr`` of a run."""
    fs = 1.0 / run.sample_time_s
    nperseg = int(round(segment_s * fs))
    f, road = scipy.signal.welch(run.road_m, fs, nperseg=nperseg)
    terms = []
    for _, output, f_low, f_high in TERMS:
        _, spectrum = scipy.signal.welch(run.outputs[output], fs, nperseg=nperseg)
        df = f[1] - f[0]
        band = (f >= max(f_low, df) - 0.5 * df) & (f <= f_high + 0.5 * df)
        gain = spectrum[band] / road[band]
        integral = float(np.trapezoid(gain, f[band]))
        if f_low == 0.0:  # [0, df]: the first bin's gain (the detrended DC bin carries no road)
            integral += float(gain[0]) * df
        terms.append(math.sqrt(integral))
    return np.array(terms)


def strategy_values(name: str, **values: Any) -> dict[str, Any]:
    """The controller node's parameter values of a compared strategy (lockstep, its files)."""
    return {"strategy": name, "mode": "lockstep", **COMPARED.get(name, {}), **values}


def run_strategy(values: Mapping[str, Any], road_m: np.ndarray, warmup_samples: int, vehicle: VehicleParameters,
                 gains: Optional[Mapping[str, float]] = None, damper: Optional[DamperMap] = None) -> np.ndarray:
    """Build the strategy as the node does from ``values``, set ``gains`` (attributes), simulate, return its terms.

    ``damper``: the damper of both the law and the simulated car in place of ``damper_file``'s.
    """
    setup = build_controller(values, vehicle=vehicle)
    for attribute, value in (gains or {}).items():
        setattr(setup.strategy, attribute, float(value))
    if damper is not None:
        setup.strategy.damper = damper
    damper = getattr(setup.strategy, "damper", None)
    run = simulate(vehicle, setup.strategy, simulation_settings(setup.settings), damper, road_m, warmup_samples)
    if run.failsafe_updates:
        raise RuntimeError(f"strategy {values['strategy']} fell to fail-safe for {run.failsafe_updates} updates")
    return equivalent_terms(run)


def comfort_criterion(terms: np.ndarray, passive: np.ndarray, v: Sequence[float] = V_COMFORT) -> float:
    """``J_v`` with each term over the passive car's (the passive car: ``sum(v)``)."""
    return float(np.dot(np.asarray(terms) / np.asarray(passive), np.asarray(v, dtype=float)))


@dataclass
class Tuning:
    """:func:`tune`'s result: the gains, every compared strategy's terms and ``J_v``, the passive car's."""

    c_sky_n_s_m: float
    alpha_s: float
    terms: dict
    criterion: dict
    passive_simulated: np.ndarray
    passive_frequency: np.ndarray
    c_sky_sweep: list
    alpha_sweep: list
    settings: dict


def tune(duration_s: float = 300.0, seed: int = 1, vehicle: Optional[VehicleParameters] = None,
         c_sky_grid: Sequence[float] = C_SKY_GRID_N_S_M, alpha_grid: Sequence[float] = ALPHA_GRID_S,
         v: Sequence[float] = V_COMFORT, damper_file: str = "config/vehicle/semi_active_damper.yaml",
         progress: bool = True) -> Tuning:
    """Tune c_sky and alpha on one road, then compare every semi-active strategy and the passive car on it."""
    vehicle = VehicleParameters() if vehicle is None else vehicle
    base = build_controller(strategy_values("semi_add", damper_file=damper_file), vehicle=vehicle)
    dt = base.settings.sample_time_s
    warmup = int(round(WARMUP_S / dt))
    road = white_road_m(duration_s + WARMUP_S, dt, seed)
    damper = base.strategy.damper
    c = vehicle.damping_n_s_m
    passive_damper = DamperMap.linear_map(c, c, response_time_s=damper.response_time_s)
    say = (lambda text: print(text, file=sys.stderr, flush=True)) if progress else (lambda text: None)
    passive = run_strategy(strategy_values("semi_add"), road, warmup, vehicle, damper=passive_damper)
    say(f"passive (simulated): {np.round(passive, 5).tolist()}")

    def sweep(name: str, attribute: str, grid: Sequence[float]) -> list[tuple[float, float, np.ndarray]]:
        rows = []
        for value in grid:
            terms = run_strategy(strategy_values(name, damper_file=damper_file), road, warmup, vehicle,
                                 {attribute: value})
            rows.append((float(value), comfort_criterion(terms, passive, v), terms))
            say(f"{name} {attribute}={value:.6g}: J_v {rows[-1][1]:.4f}")
        return rows

    c_sweep = sweep("semi_skyhook_continuous", "c_sky_n_s_m", c_sky_grid)
    a_sweep = sweep("semi_sh_add", "alpha_s", alpha_grid)
    c_sky = min(c_sweep, key=lambda row: row[1])[0]
    alpha = min(a_sweep, key=lambda row: row[1])[0]
    tuned = {"semi_skyhook_continuous": {"c_sky_n_s_m": c_sky}, "semi_sh_add": {"alpha_s": alpha}}
    terms = {"passive": passive}
    for name in COMPARED:
        terms[name] = run_strategy(strategy_values(name, damper_file=damper_file), road, warmup, vehicle,
                                   tuned.get(name))
        say(f"{name}: J_v {comfort_criterion(terms[name], passive, v):.4f}")
    return Tuning(c_sky_n_s_m=c_sky, alpha_s=alpha, terms=terms,
                  criterion={name: comfort_criterion(t, passive, v) for name, t in terms.items()},
                  passive_simulated=passive, passive_frequency=passive_terms(vehicle),
                  c_sky_sweep=[(value, j) for value, j, _ in c_sweep],
                  alpha_sweep=[(value, j) for value, j, _ in a_sweep],
                  settings={"duration_s": duration_s, "seed": seed, "damper_file": damper_file, "v": list(v),
                            "road": f"white z_r over {ROAD_BAND_HZ[0]:g}-{ROAD_BAND_HZ[1]:g} Hz, RMS {ROAD_RMS_M} m",
                            "segment_s": SEGMENT_S})


def gains_file_text(tuning: Tuning, command: str) -> str:
    """The gains file: the ``semi_active:`` block, the run's figures in comments."""
    s = tuning.settings
    lines = [
        "# Semi-active laws' gains (runtime.strategies.load_semi_active_gains; docs/controller.md \"Semi-active",
        "# strategies\"). Tuned on the criterion J_v of docs/method.md Section 2 with the comfort weighting",
        f"# v = {s['v']}, each term over the passive car's (passive: J_v = {sum(s['v']):g}), on equivalent gains",
        "# (output spectrum over road spectrum) of the 1 ms closed-loop simulation (design/semi_active.py):",
        f"# {s['road']}, {s['duration_s']:g} s, seed {s['seed']}, Welch segments {s['segment_s']:g} s,",
        f"# damper {s['damper_file']}. Reproduce (about 2 minutes):",
        f"#   {command}",
        "#",
        f"# {'strategy':<26}" + "".join(f"{name:>15}" for name in TERM_NAMES) + f"{'J_v':>9}",
    ]
    for name, terms in tuning.terms.items():
        label = "passive (simulated)" if name == "passive" else name
        lines.append(f"# {label:<26}" + "".join(f"{t:15.5f}" for t in terms) + f"{tuning.criterion[name]:9.3f}")
    lines.append(f"# {'passive (frequency domain)':<26}" + "".join(f"{t:15.5f}" for t in tuning.passive_frequency))
    sweeps = (("c_sky [N s/m]: J_v", [f"{c:.0f}: {j:.3f}" for c, j in tuning.c_sky_sweep]),
              ("alpha [s] (crossover [Hz]): J_v", [f"{a:.4f} ({1 / (2 * math.pi * a):.2f}): {j:.3f}"
                                                   for a, j in tuning.alpha_sweep]))
    for title, items in sweeps:
        lines.append(f"# sweep of {title}:")
        lines += ["#   " + ", ".join(items[i:i + 5]) for i in range(0, len(items), 5)]
    lines += [f"{SEMI_ACTIVE_BLOCK}:",
              f"  c_sky_n_s_m: {tuning.c_sky_n_s_m:.6g}   # semi_skyhook_continuous: the sky damping",
              f"  alpha_s: {tuning.alpha_s:.6g}   # semi_sh_add: crossover 1 / (2 pi alpha) = "
              f"{1 / (2 * math.pi * tuning.alpha_s):.3g} Hz",
              ""]
    return "\n".join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Tune and compare; write the gains file (``--output``) or print it. 2 for bad input."""
    parser = argparse.ArgumentParser(prog="python -m suspension_control.design.semi_active",
                                     description="Tune the semi-active laws on the criterion and compare them.")
    parser.add_argument("--output", help="gains file to write (default: print it)")
    parser.add_argument("--duration", type=float, default=300.0, help="simulated time after the warm-up [s]")
    parser.add_argument("--seed", type=int, default=1, help="road seed")
    parser.add_argument("--damper-file", default="config/vehicle/semi_active_damper.yaml", help="the damper map")
    args = parser.parse_args(argv)
    if not args.duration >= 10 * SEGMENT_S:
        print_error(PROGRAM, f"--duration: must be >= {10 * SEGMENT_S:g} s (ten Welch segments), got {args.duration}")
        return 2
    try:
        tuning = tune(args.duration, args.seed, damper_file=args.damper_file)
    except ConfigError as exc:
        print_error(PROGRAM, exc)
        return 2
    command = "python -m suspension_control.design.semi_active" + (f" --output {args.output}" if args.output else "") \
        + (f" --duration {args.duration:g}" if args.duration != 300.0 else "") \
        + (f" --seed {args.seed}" if args.seed != 1 else "") \
        + (f" --damper-file {args.damper_file}" if args.damper_file != "config/vehicle/semi_active_damper.yaml" else "")
    text = gains_file_text(tuning, command)
    if args.output:
        write_text_atomically(Path(args.output), text)
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
