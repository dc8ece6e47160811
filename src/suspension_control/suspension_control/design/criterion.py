"""The industrial performance criterion (docs/method.md Section 2) and grid studies.

``I_{f1->f2}(x) = sqrt(integral_{f1}^{f2} |x(j 2 pi f)|^2 df)`` on the closed-loop
transfers from the road z_r, and ``J_v`` over a grid S of design parameters, each term
normalized by its largest value over S. Plain numpy (plus concurrent.futures for grids),
no ROS.
"""
from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from suspension_core.linear_models import OUTPUT_NAMES, ActuatorLag, controller_loop, passive_loop
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters

from .hinf_norm import frequency_response

#: The four criterion terms: (name, output of the loop, band [Hz]), in the order of v.
TERMS: tuple[tuple[str, str, float, float], ...] = (
    ("I_zs_acc_4_30", "z_s_acc", 4.0, 30.0),   # comfort, high frequency: z_s''/z_r over [4, 30] Hz
    ("I_zs_0_5", "z_s", 0.0, 5.0),             # comfort, low frequency: z_s/z_r over [0, 5] Hz
    ("I_zus_0_20", "z_us", 0.0, 20.0),         # road holding: z_us/z_r over [0, 20] Hz
    ("I_zdef_0_20", "z_def", 0.0, 20.0),       # suspension travel: z_def/z_r over [0, 20] Hz
)
TERM_NAMES: tuple[str, ...] = tuple(t[0] for t in TERMS)
#: The two reference weightings of docs/method.md Section 2.
V_COMFORT: tuple[float, ...] = (10.0, 10.0, 1.0, 1.0)
V_ROADHOLDING: tuple[float, ...] = (1.0, 1.0, 10.0, 10.0)
#: Frequency step of the I integrals [Hz] (trapezoidal rule); resonances here are > 0.3 Hz wide.
FREQUENCY_STEP_HZ = 0.005


def band_integral(loop: StateSpace, output: str, f_low_hz: float, f_high_hz: float,
                  step_hz: float = FREQUENCY_STEP_HZ) -> float:
    """``I_{f1->f2}`` of one output of a loop with input z_r.

    Parameters
    ----------
    loop : StateSpace
        Input z_r, outputs :data:`~suspension_core.linear_models.OUTPUT_NAMES`.
    output : str
        One of ``z_s``, ``z_def``, ``z_s_acc``, ``z_us``.
    f_low_hz, f_high_hz : float
        The band.
    """
    row = OUTPUT_NAMES.index(output)
    count = int(math.ceil((f_high_hz - f_low_hz) / step_hz)) + 1
    f = np.linspace(f_low_hz, f_high_hz, count)
    g = frequency_response(StateSpace(loop.A, loop.B, loop.C[row:row + 1], loop.D[row:row + 1]), 2 * np.pi * f)
    return float(np.sqrt(np.trapezoid(np.abs(g[:, 0, 0]) ** 2, f)))


def criterion_terms(loop: StateSpace, step_hz: float = FREQUENCY_STEP_HZ) -> np.ndarray:
    """The four I terms of a loop, in the order of :data:`TERMS` (shape (4,))."""
    return np.array([band_integral(loop, out, lo, hi, step_hz) for _, out, lo, hi in TERMS])


def passive_terms(vehicle: VehicleParameters, actuator: ActuatorLag | None = None) -> np.ndarray:
    """The passive car's I terms: the baseline every report shows (with ``actuator``: the
    passive law applied through that actuator's lag)."""
    return criterion_terms(passive_loop(vehicle, actuator))


def normalized_criterion(terms: np.ndarray, v: Sequence[float], normalizer: np.ndarray | None = None) -> np.ndarray:
    """``J_v`` for every point of a grid of terms.

    Parameters
    ----------
    terms : numpy.ndarray
        Shape ``(..., 4)``; NaN marks a failed point (ignored in the maxima, J is NaN there).
    v : sequence of 4 floats
        Weighting.
    normalizer : numpy.ndarray, optional
        The per-term maxima over S (default: computed from ``terms``).

    Returns
    -------
    numpy.ndarray
        Shape ``terms.shape[:-1]``.
    """
    terms = np.asarray(terms, dtype=float)
    if normalizer is None:
        normalizer = np.nanmax(terms.reshape(-1, 4), axis=0)
    return np.tensordot(terms / normalizer, np.asarray(v, dtype=float), axes=([-1], [0]))


@dataclass
class GridStudy:
    """A criterion grid over two design parameters.

    Attributes
    ----------
    names : tuple of str
        The two parameter names (e.g. ``("rho1", "rho2")``).
    values : tuple of numpy.ndarray
        The grid values of each parameter (axis 0, axis 1).
    terms : numpy.ndarray
        Shape ``(n0, n1, 4)``, NaN where the design failed.
    extra : dict of numpy.ndarray
        Per-point extras (e.g. ``gamma``), shape ``(n0, n1)``.
    errors : list of str
        The failed points, in words.
    passive : numpy.ndarray
        Passive terms (shape (4,)).
    elapsed_s : float
        Wall-clock time of the study.
    """

    names: tuple[str, str]
    values: tuple[np.ndarray, np.ndarray]
    terms: np.ndarray
    extra: dict
    errors: list
    passive: np.ndarray
    elapsed_s: float

    def criterion(self, v: Sequence[float]) -> np.ndarray:
        return normalized_criterion(self.terms, v)

    def optimum(self, v: Sequence[float]) -> dict:
        """The grid point minimizing ``J_v``: parameters, J, terms, and the terms relative to passive."""
        j = self.criterion(v)
        idx = np.unravel_index(int(np.nanargmin(j)), j.shape)
        terms = self.terms[idx]
        normalizer = np.nanmax(self.terms.reshape(-1, 4), axis=0)
        return {
            "v": [float(x) for x in v],
            self.names[0]: float(self.values[0][idx[0]]),
            self.names[1]: float(self.values[1][idx[1]]),
            "J_v": float(j[idx]),
            "J_v_passive": float(normalized_criterion(self.passive, v, normalizer)),
            "terms": {name: float(t) for name, t in zip(TERM_NAMES, terms)},
            "terms_passive": {name: float(t) for name, t in zip(TERM_NAMES, self.passive)},
            "terms_over_passive": {name: float(t / p) for name, t, p in zip(TERM_NAMES, terms, self.passive)},
            **{key: float(val[idx]) for key, val in self.extra.items()},
        }


#: Largest number of grid points one worker task evaluates (a point costs ~0.1 s, a task
#: adds well under 1 ms: small tasks keep the workers busy to the end).
MAX_CHUNK_POINTS = 4


def _evaluate_chunk(task: tuple) -> list[tuple]:
    """Worker: evaluate ``point_function`` on a chunk of grid points (runs in a child process)."""
    point_function, args, points = task
    out = []
    for i, j, a, b in points:
        try:
            terms, extra = point_function(a, b, *args)
            out.append((i, j, terms, extra, None))
        except Exception as exc:  # noqa: BLE001 - a failed point is recorded, the study goes on
            out.append((i, j, None, None, f"{type(exc).__name__}: {exc}"))
    return out


def grid_study(point_function: Callable, args: tuple, names: tuple[str, str], values0: Sequence[float],
               values1: Sequence[float], passive: np.ndarray, workers: int | None = None,
               progress: bool = True, label: str = "grid") -> GridStudy:
    """Evaluate ``point_function(a, b, *args) -> (terms, extra_dict)`` on a 2-D grid.

    Runs on ``workers`` processes (default: every core) in chunks, printing progress to
    stderr. ``point_function`` must be a module-level function (it is pickled).

    With several workers the first point is evaluated here before the pool starts: a
    forked worker then inherits what it prepared once per process (the compiled cvxpy
    problem of the LMI synthesis, 0.5-0.9 s). Chunks are small (at most
    ``MAX_CHUNK_POINTS``) so that the workers end together.
    """
    values0, values1 = np.asarray(values0, dtype=float), np.asarray(values1, dtype=float)
    points = [(i, j, float(a), float(b)) for i, a in enumerate(values0) for j, b in enumerate(values1)]
    workers = max(1, min(workers or os.cpu_count() or 1, len(points)))
    chunk = max(1, min(MAX_CHUNK_POINTS, len(points) // (8 * workers)))
    terms = np.full((len(values0), len(values1), 4), np.nan)
    extra: dict[str, np.ndarray] = {}
    errors: list[str] = []
    start = time.perf_counter()
    done = 0

    def collect(results: list[tuple]) -> None:
        nonlocal done
        for i, j, t, e, err in results:
            done += 1
            if err is not None:
                errors.append(f"{names[0]}={values0[i]:.4g}, {names[1]}={values1[j]:.4g}: {err}")
                continue
            terms[i, j] = t
            for key, val in e.items():
                extra.setdefault(key, np.full(terms.shape[:2], np.nan))[i, j] = val
        if progress:
            elapsed = time.perf_counter() - start
            print(f"\r[{label}] {done}/{len(points)} points, {elapsed:.1f} s", end="", file=sys.stderr, flush=True)

    if workers == 1:
        chunks = [points[k:k + chunk] for k in range(0, len(points), chunk)]
        for c in chunks:
            collect(_evaluate_chunk((point_function, args, c)))
    else:
        collect(_evaluate_chunk((point_function, args, points[:1])))
        rest = points[1:]
        tasks = [(point_function, args, rest[k:k + chunk]) for k in range(0, len(rest), chunk)]
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for result in pool.map(_evaluate_chunk, tasks):
                collect(result)
    if progress:
        print(file=sys.stderr)
    return GridStudy(names=names, values=(values0, values1), terms=terms, extra=extra, errors=errors,
                     passive=np.asarray(passive, dtype=float), elapsed_s=time.perf_counter() - start)


def controller_terms(vehicle: VehicleParameters, controller: StateSpace, c0_n_s_per_m: float,
                     inputs: Sequence[str] = ("deflection_m",), actuator: ActuatorLag | None = None) -> np.ndarray:
    """I terms of the car with ``u = K y - c0 z_def'`` (y: the measurements ``inputs``), through
    ``actuator``'s lag when given (:func:`suspension_core.linear_models.controller_loop`)."""
    return criterion_terms(controller_loop(vehicle, controller, c0_n_s_per_m, inputs, actuator))
