"""LPV controllers interpolated between independently designed vertex controllers.

With one common Lyapunov pair over the polytope (:func:`.lmi.synthesize_polytopic`) the
comfort end of this car's polytope comes out road-holding-like (docs/design.md, "Why one
common Lyapunov pair is not enough"). Here each vertex is instead its own LTI design, and
the LPV controller runs them side by side on the same measurements and blends their
outputs,

    x_i' = A_i x_i + B_i y   (every i),      u = sum_i alpha_i(rho) (C_i x_i + D_i y),

which is a polytopic controller in the runtime's sense (vertex i: the block-diagonal A and
the stacked B of all of them, C = C_i in block i, D = D_i): frozen at a vertex it *is* that
vertex's LTI controller. Nothing makes such a blend stable by construction, so it is
verified: frozen rho on a dense grid (stable, H-infinity norm reported), and for varying
rho one Lyapunov matrix P common to the closed loops at the vertices. Only C and D of the
controller blend, so the closed-loop A is affine in alpha and ``A(alpha)' P + P A(alpha) < 0``
holds for every alpha once it holds at the vertices: stability for any rho trajectory,
however fast (quadratic stability), so the scheduler needs no rate limit.

Plain Python (numpy, cvxpy), no ROS.
"""
from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import cvxpy as cp
import numpy as np
import scipy.linalg

from suspension_core.polytope import blend_systems
from suspension_core.state_space import StateSpace

from .hinf_norm import hinf_norm
from .lmi import SynthesisError, closed_loop
from .weights import GeneralizedPlant

#: Frozen-rho verification grid (points over the parameter range, vertices included).
FROZEN_GRID_POINTS = 41
#: The frozen H-infinity norm is computed at every NORM_EVERY-th grid point (stability at all).
NORM_EVERY = 5
#: Strictness of the Lyapunov inequalities (with P >= I, in balanced coordinates).
LYAPUNOV_EPS = 1e-6


def output_blend_vertices(controllers: Sequence[StateSpace]) -> list[StateSpace]:
    """Vertex matrices of the output-blended controller (see the module docstring)."""
    A = scipy.linalg.block_diag(*(k.A for k in controllers))
    B = np.vstack([k.B for k in controllers])
    orders = [k.n_states for k in controllers]
    vertices = []
    for i, k in enumerate(controllers):
        C = np.zeros((k.C.shape[0], sum(orders)))
        start = sum(orders[:i])
        C[:, start:start + orders[i]] = k.C
        vertices.append(StateSpace(A, B, C, k.D.copy()))
    return vertices


def require_stable_ends(controllers: Sequence[StateSpace]) -> None:
    """Every end controller must be stable itself: blended by outputs, each one runs all the
    time, also while the other one is applied.

    Raises
    ------
    SynthesisError
        Naming the vertex and its least stable pole.
    """
    for i, k in enumerate(controllers):
        pole = float(np.max(np.linalg.eigvals(k.A).real)) if k.n_states else -math.inf
        if not pole < 0.0:
            raise SynthesisError(f"the vertex {i} controller is unstable itself (pole with real part {pole:.4g} 1/s), "
                                 "so it cannot run beside the other one")


@dataclass
class InterpolationCheck:
    """What :func:`verify_interpolated` found.

    Attributes
    ----------
    rho : numpy.ndarray
        The frozen grid (values of the scheduling parameter).
    max_real_eig : numpy.ndarray
        Largest real part of the closed-loop eigenvalues at each grid point [1/s].
    norm_rho, norms : numpy.ndarray
        Where the frozen H-infinity norm of the generalized plant's loop was computed, and its value.
    lyapunov_margin : float
        Largest eigenvalue of ``A_i' P + P A_i`` over the vertices, with P >= I (< 0: proven).
    """

    rho: np.ndarray
    max_real_eig: np.ndarray
    norm_rho: np.ndarray
    norms: np.ndarray
    lyapunov_margin: float


def verify_interpolated(plant_at: Callable[[float], GeneralizedPlant], weights_at: Callable[[float], Sequence[float]],
                        vertices: Sequence[StateSpace], physical_loops: Sequence[np.ndarray],
                        bounds: tuple[float, float]) -> InterpolationCheck:
    """Verify an output-blended controller frozen on a grid and under any rate of rho.

    Parameters
    ----------
    plant_at : callable
        rho -> generalized plant.
    weights_at : callable
        rho -> vertex weights alpha.
    vertices : sequence of StateSpace
        Output-blend vertex controllers in synthesis form (from y to u_hinf).
    physical_loops : sequence of numpy.ndarray
        The closed-loop A of the car with each implemented vertex controller.
    bounds : (float, float)
        Range of rho.

    Raises
    ------
    SynthesisError
        A frozen point is unstable, or no common Lyapunov matrix is found.
    """
    grid = np.linspace(bounds[0], bounds[1], FROZEN_GRID_POINTS)
    eigs, norm_rho, norms = [], [], []
    for index, rho in enumerate(grid):
        loop = closed_loop(plant_at(float(rho)), blend_systems(vertices, weights_at(float(rho))))
        eig = float(np.max(np.linalg.eigvals(loop.A).real))
        eigs.append(eig)
        if not eig < 0.0:
            raise SynthesisError(f"the interpolated controller is unstable frozen at rho = {rho:.4g} "
                                 f"(max Re(eig) = {eig:.4g})")
        if index % NORM_EVERY == 0 or index == grid.size - 1:
            norm_rho.append(float(rho))
            norms.append(hinf_norm(loop)[0])
    margin = common_lyapunov_margin(physical_loops)
    if not margin < 0.0:
        raise SynthesisError("no Lyapunov matrix common to the vertex closed loops was found (margin "
                             f"{margin:.3g}): stability under a varying rho is not proven")
    return InterpolationCheck(rho=grid, max_real_eig=np.array(eigs), norm_rho=np.array(norm_rho),
                              norms=np.array(norms), lyapunov_margin=margin)


def common_lyapunov_margin(loops: Sequence[np.ndarray]) -> float:
    """Find P >= I with ``A_i' P + P A_i < 0`` for every i; return the largest eigenvalue of those.

    Solved in balanced coordinates where the mean loop's Lyapunov matrix is the identity
    (the controller states are scaled arbitrarily: without this Clarabel fails on these
    loops); the returned margin is recomputed from the P found (``inf`` when none).
    """
    mean = sum(loops) / len(loops)
    _, T = scipy.linalg.matrix_balance(mean, permute=False)
    T_inv = np.linalg.inv(T)
    balanced = [T_inv @ a @ T for a in loops]
    q = scipy.linalg.solve_continuous_lyapunov((sum(balanced) / len(balanced)).T, -np.eye(mean.shape[0]))
    R = np.linalg.cholesky(0.5 * (q + q.T)).T
    R_inv = np.linalg.inv(R)
    work = [R @ a @ R_inv for a in balanced]
    n = mean.shape[0]
    P = cp.Variable((n, n), symmetric=True)
    constraints = [P >> np.eye(n)]
    for a in work:
        m = a.T @ P + P @ a
        constraints.append(0.5 * (m + m.T) << -LYAPUNOV_EPS * np.eye(n))
    problem = cp.Problem(cp.Minimize(cp.norm(P, "fro")), constraints)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # judged below from the P found, whatever the status
        try:
            problem.solve(solver=cp.CLARABEL)
        except cp.error.SolverError:
            return math.inf
    if P.value is None or not np.all(np.isfinite(P.value)):
        return math.inf
    p = 0.5 * (P.value + P.value.T)
    if np.min(np.linalg.eigvalsh(p)) <= 0.0:
        return math.inf
    return float(max(np.max(np.linalg.eigvalsh(a.T @ p + p @ a)) for a in work))
