"""Discretization of controllers and of the sampled closed loop (1 kHz runtime loop).

Plain numpy/scipy, no ROS.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from .models import StateSpace

#: Discretization methods a vertex-controller file may name.
METHODS: tuple[str, ...] = ("tustin", "zoh")


def discretize(system: StateSpace, sample_time_s: float, method: str = "tustin") -> StateSpace:
    """Discretize a continuous-time system.

    Parameters
    ----------
    system : StateSpace
        Continuous-time model.
    sample_time_s : float
        Sample time T (> 0).
    method : {"tustin", "zoh"}
        ``tustin``: bilinear transform s = 2/T (z - 1)/(z + 1), without prewarping, in the
        realization ``A_d = (I - A T/2)^-1 (I + A T/2)``, ``B_d = (I - A T/2)^-1 B T``,
        ``C_d = C (I - A T/2)^-1``, ``D_d = D + C (I - A T/2)^-1 B T/2``.
        ``zoh``: exact for an input held over each sample (the state keeps its meaning).

    Returns
    -------
    StateSpace
        ``x[k+1] = A_d x[k] + B_d u[k]``, ``y[k] = C_d x[k] + D_d u[k]``.
    """
    if not (np.isfinite(sample_time_s) and sample_time_s > 0.0):
        raise ValueError(f"sample time must be a positive finite number, got {sample_time_s!r}")
    A, B, C, D = system.A, system.B, system.C, system.D
    n, m = A.shape[0], B.shape[1]
    T = float(sample_time_s)
    if method == "tustin":
        lhs = np.eye(n) - 0.5 * T * A
        Ad = np.linalg.solve(lhs, np.eye(n) + 0.5 * T * A)
        Bd = np.linalg.solve(lhs, T * B)
        Cd = np.linalg.solve(lhs.T, C.T).T
        Dd = D + 0.5 * C @ Bd
        return StateSpace(Ad, Bd, Cd, Dd)
    if method == "zoh":
        block = np.zeros((n + m, n + m))
        block[:n, :n], block[:n, n:] = A * T, B * T
        expm = scipy.linalg.expm(block)
        return StateSpace(expm[:n, :n], expm[:n, n:], C.copy(), D.copy())
    raise ValueError(f"unknown discretization method {method!r} (known: {', '.join(METHODS)})")


def sampled_loop(car: StateSpace, controller_d: StateSpace, sample_time_s: float, measured_row: int = 1,
                 delay_samples: int = 0) -> StateSpace:
    """Discrete closed loop of a car sampled at T with a discrete controller.

    The car (inputs ``[z_r, u]``, from :func:`~suspension_control.design.models.quarter_car`)
    is discretized with a zero-order hold on both inputs (u is held by the runtime; the
    road is treated as held too, an approximation that only matters near Nyquist). The
    controller reads ``y[k] = z_def(kT)`` and its output is applied at once
    (``delay_samples = 0``) or one sample later (``1``, a runtime that computes u[k] from
    y[k] and applies it at the next tick).

    Returns
    -------
    StateSpace
        Discrete closed loop, input z_r, outputs the car's outputs, state ``[x_p, x_k(, u_prev)]``.
    """
    plant = discretize(car, sample_time_s, "zoh")
    Ap, br, bu = plant.A, plant.B[:, :1], plant.B[:, 1:]
    cy = plant.C[measured_row:measured_row + 1]
    dr, du = plant.D[:, :1], plant.D[:, 1:]
    Ak, Bk, Ck, Dk = controller_d.A, controller_d.B, controller_d.C, controller_d.D
    nk = Ak.shape[0]
    if delay_samples == 0:
        A = np.block([[Ap + bu @ Dk @ cy, bu @ Ck], [Bk @ cy, Ak]])
        B = np.vstack([br, np.zeros((nk, 1))])
        C = np.hstack([plant.C + du @ Dk @ cy, du @ Ck])
        return StateSpace(A, B, C, dr.copy())
    if delay_samples == 1:
        A = np.block([
            [Ap, np.zeros((4, nk)), bu],
            [Bk @ cy, Ak, np.zeros((nk, 1))],
            [Dk @ cy, Ck, np.zeros((1, 1))],
        ])
        B = np.vstack([br, np.zeros((nk + 1, 1))])
        C = np.hstack([plant.C, np.zeros((plant.C.shape[0], nk)), du])
        return StateSpace(A, B, C, dr.copy())
    raise ValueError(f"delay_samples must be 0 or 1, got {delay_samples}")


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus (0 for an empty matrix)."""
    if matrix.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))
