"""Discretization of controllers and of the sampled closed loop (1 kHz runtime loop).

Plain numpy/scipy, no ROS.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from suspension_core.state_space import StateSpace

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


def sampled_loop(car: StateSpace, controller_d: StateSpace, sample_time_s: float, measured_row: int | list[int] = 1,
                 delay_samples: int = 0) -> StateSpace:
    """Discrete closed loop of a car sampled at T with a discrete controller.

    The car (inputs ``[z_r, u]``, from :func:`~suspension_core.linear_models.quarter_car`)
    is discretized with a zero-order hold on both inputs (u is held by the runtime; the
    road is treated as held too, an approximation that only matters near Nyquist). The
    controller reads ``y[k]``, the measured rows at ``t = kT``, and its output is applied at
    once (``delay_samples = 0``) or one sample later (``1``, a runtime that computes u[k]
    from y[k] and applies it at the next tick).

    A measured row that depends directly on u (z_s'', through ``1 / m_s``) is sampled as
    the plant produces it: the plant backends compute the acceleration at the end of a
    step under the force applied over that step (``PlantState.sprung_accel_m_s2``), so
    ``y[k] = C_y x_p[k] + D_yu u_applied[k-1]``, the force of the previous sample, not the
    one being computed from y[k]. There is no algebraic loop, even though the Tustin
    controller has a direct term for that input; the force of the previous sample is an
    extra loop state.

    Parameters
    ----------
    car : StateSpace
        Continuous car model, inputs ``[z_r, u]``.
    controller_d : StateSpace
        Discrete controller, one input per measured row, in that order.
    sample_time_s : float
        T [s].
    measured_row : int or list of int
        Rows of ``car.C`` the controller measures (1 = z_def, 2 = z_s'';
        :func:`~suspension_core.linear_models.measured_rows`).
    delay_samples : {0, 1}
        Samples between computing u and applying it.

    Returns
    -------
    StateSpace
        Discrete closed loop, input z_r, outputs the car's outputs (sampled at kT with the
        force applied from kT on), state ``[x_p, x_k, u_c[k-1], ..., u_c[k-L]]`` with the
        past computed forces as far back as needed (L = delay, plus one when a measured row
        depends on u).
    """
    if delay_samples not in (0, 1):
        raise ValueError(f"delay_samples must be 0 or 1, got {delay_samples}")
    rows = [measured_row] if isinstance(measured_row, int) else list(measured_row)
    plant = discretize(car, sample_time_s, "zoh")
    Ap, br, bu = plant.A, plant.B[:, :1], plant.B[:, 1:]
    cy, dyr, dyu = plant.C[rows], plant.D[rows, :1], plant.D[rows, 1:]
    dr, du = plant.D[:, :1], plant.D[:, 1:]
    Ak, Bk, Ck, Dk = controller_d.A, controller_d.B, controller_d.C, controller_d.D
    if Dk.shape[1] != len(rows):
        raise ValueError(f"the controller has {Dk.shape[1]} inputs, {len(rows)} measured rows given")
    n_p, n_k, n_u = Ap.shape[0], Ak.shape[0], bu.shape[1]
    feedthrough = bool(np.any(dyu != 0.0))
    n_hist = delay_samples + (1 if feedthrough else 0)
    n = n_p + n_k + n_u * n_hist

    def past(j: int) -> np.ndarray:
        """Selector of u_c[k-1-j] in the loop state."""
        sel = np.zeros((n_u, n))
        sel[:, n_p + n_k + j * n_u:n_p + n_k + (j + 1) * n_u] = np.eye(n_u)
        return sel

    y_x = np.hstack([cy, np.zeros((len(rows), n - n_p))])
    if feedthrough:  # the sample reflects the force applied over the previous sample
        y_x = y_x + dyu @ past(delay_samples)
    u_x = Dk @ y_x  # computed force u_c[k] = C_k x_k + D_k y[k]
    u_x[:, n_p:n_p + n_k] += Ck
    u_r = Dk @ dyr
    applied_x, applied_r = (u_x, u_r) if delay_samples == 0 else (past(delay_samples - 1), np.zeros((n_u, 1)))
    A = np.zeros((n, n))
    A[:n_p, :n_p] = Ap
    A[:n_p] += bu @ applied_x
    A[n_p:n_p + n_k, n_p:n_p + n_k] = Ak
    A[n_p:n_p + n_k] += Bk @ y_x
    B = np.zeros((n, 1))
    B[:n_p] = br + bu @ applied_r
    B[n_p:n_p + n_k] = Bk @ dyr
    if n_hist:
        A[n_p + n_k:n_p + n_k + n_u] = u_x
        B[n_p + n_k:n_p + n_k + n_u] = u_r
        for j in range(1, n_hist):
            A[n_p + n_k + j * n_u:n_p + n_k + (j + 1) * n_u] = past(j - 1)
    C = np.hstack([plant.C, np.zeros((plant.C.shape[0], n - n_p))]) + du @ applied_x
    D = dr + du @ applied_r
    return StateSpace(A, B, C, D)


def spectral_radius(matrix: np.ndarray) -> float:
    """Largest eigenvalue modulus (0 for an empty matrix)."""
    if matrix.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))
