"""The industrial performance criterion (docs/method.md Section 2) and grid studies.

``I_{f1->f2}(x) = sqrt(integral_{f1}^{f2} |x(j 2 pi f)|^2 df)`` on the closed-loop
transfers from the road z_r, and ``J_v`` over a grid S of design parameters, each term
normalized by its largest value over S. Plain numpy (grids run on the sweep engine,
:mod:`suspension_control.sweeps.engine`), no ROS.
"""
from __future__ import annotations

import functools
import math
import time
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


def _grid_point(task: dict, point_function: Callable, args: tuple) -> dict:
    """Sweep task (on a worker): one grid point's four terms and extras, as flat results."""
    terms, extra = point_function(task["value0"], task["value1"], *args)
    terms = np.asarray(terms, dtype=float)
    if terms.shape != (len(TERM_NAMES),):
        raise ValueError(f"the point function returned terms of shape {terms.shape}, not ({len(TERM_NAMES)},)")
    return {**{name: float(t) for name, t in zip(TERM_NAMES, terms)}, **{f"extra:{k}": v for k, v in extra.items()}}


def grid_study(point_function: Callable, args: tuple, names: tuple[str, str], values0: Sequence[float],
               values1: Sequence[float], passive: np.ndarray, workers: int | None = None,
               progress: bool = True, label: str = "grid", scheduler: str | None = None) -> GridStudy:
    """Evaluate ``point_function(a, b, *args) -> (terms, extra_dict)`` on a 2-D grid.

    One sweep task per grid point on the sweep engine
    (:func:`suspension_control.sweeps.engine.run_sweep`, in memory: nothing written):
    ``workers`` processes of an embedded cluster (default: every core) or the Dask cluster
    at ``scheduler``, with progress on stderr. ``point_function`` must be a module-level
    function (it is pickled). A point whose function raises is NaN in ``terms`` and listed
    in ``errors``; the results do not depend on the number of workers.

    Raises
    ------
    suspension_control.sweeps.engine.SweepError
        The scheduler is unreachable or has no worker.
    """
    from suspension_control.sweeps.engine import run_sweep

    values0, values1 = np.asarray(values0, dtype=float), np.asarray(values1, dtype=float)
    # Zero-padded ids: the engine orders records by task_id, which is then the grid's order.
    tasks = [{"task_id": f"{i:05d}-{j:05d}", "index0": i, "index1": j, "value0": float(a), "value1": float(b)}
             for i, a in enumerate(values0) for j, b in enumerate(values1)]
    terms = np.full((len(values0), len(values1), len(TERM_NAMES)), np.nan)
    extra: dict[str, np.ndarray] = {}
    errors: list[str] = []
    start = time.perf_counter()
    run = run_sweep(tasks, functools.partial(_grid_point, point_function=point_function, args=args), None,
                    scheduler=scheduler, workers=workers, progress=progress, label=label)
    for record in run.records:
        i, j = record["index0"], record["index1"]
        if record["error"] is not None:
            errors.append(f"{names[0]}={values0[i]:.4g}, {names[1]}={values1[j]:.4g}: {record['error']}")
            continue
        terms[i, j] = [record[name] for name in TERM_NAMES]
        for key, val in record.items():
            if key.startswith("extra:"):
                extra.setdefault(key[len("extra:"):], np.full(terms.shape[:2], np.nan))[i, j] = val
    return GridStudy(names=names, values=(values0, values1), terms=terms, extra=extra, errors=errors,
                     passive=np.asarray(passive, dtype=float), elapsed_s=time.perf_counter() - start)


def controller_terms(vehicle: VehicleParameters, controller: StateSpace, c0_n_s_per_m: float,
                     inputs: Sequence[str] = ("deflection_m",), actuator: ActuatorLag | None = None) -> np.ndarray:
    """I terms of the car with ``u = K y - c0 z_def'`` (y: the measurements ``inputs``), through
    ``actuator``'s lag when given (:func:`suspension_core.linear_models.controller_loop`)."""
    return criterion_terms(controller_loop(vehicle, controller, c0_n_s_per_m, inputs, actuator))
