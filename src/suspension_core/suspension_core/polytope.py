"""Polytopic interpolation weights (docs/method.md Section 4).

Vertex order, shared with the vertex-controller file: vertex ``i`` sits at
``bounds[j, 0]`` when bit ``j`` of ``i`` is 0 and at ``bounds[j, 1]`` when it is 1.
Plain numpy, no ROS.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from suspension_core.state_space import StateSpace


def vertex_coordinates(bounds: np.ndarray) -> np.ndarray:
    """Coordinates of the ``2**n`` vertices of the box ``bounds`` (shape (n, 2)), in vertex order.

    Returns
    -------
    numpy.ndarray
        Shape ``(2**n, n)``; row i is vertex i.
    """
    bounds = np.asarray(bounds, dtype=float).reshape(-1, 2)
    n = bounds.shape[0]
    coords = np.empty((2 ** n, n))
    for i in range(2 ** n):
        for j in range(n):
            coords[i, j] = bounds[j, (i >> j) & 1]
    return coords


def polytope_weights(rho: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Convex weights of the box vertices for a scheduling point ``rho``.

    Each weight is the product over the parameters of the normalized distance of rho to
    the opposite face: ``(max_j - rho_j) / (max_j - min_j)`` when the vertex sits at
    ``min_j`` and ``(rho_j - min_j) / (max_j - min_j)`` when it sits at ``max_j``.

    Parameters
    ----------
    rho : numpy.ndarray
        Scheduling values, shape ``(n,)``; clipped to the bounds.
    bounds : numpy.ndarray
        Shape ``(n, 2)``, ``[min, max]`` per parameter, ``min < max``.

    Returns
    -------
    numpy.ndarray
        Shape ``(2**n,)``, non-negative, summing to 1, in vertex order. ``n = 0`` gives ``[1.0]``.
    """
    bounds = np.asarray(bounds, dtype=float).reshape(-1, 2)
    rho = np.asarray(rho, dtype=float).reshape(-1)
    n = bounds.shape[0]
    if rho.shape[0] != n:
        raise ValueError(f"rho has {rho.shape[0]} values but there are {n} scheduling parameters")
    if n == 0:
        return np.ones(1)
    low, high = bounds[:, 0], bounds[:, 1]
    if not np.all(high > low):
        raise ValueError(f"bounds must satisfy min < max for every parameter, got {bounds.tolist()}")
    t = (np.clip(rho, low, high) - low) / (high - low)  # 0 at min, 1 at max
    weights = np.ones(2 ** n)
    for i in range(2 ** n):
        for j in range(n):
            weights[i] *= t[j] if (i >> j) & 1 else 1.0 - t[j]
    return weights


def blend_systems(systems: Sequence[StateSpace], weights: Sequence[float]) -> StateSpace:
    """The weighted sum ``sum_i w_i [A_i B_i; C_i D_i]`` of vertex systems of one shape.

    With the weights of :func:`polytope_weights` it is the LPV system frozen at a
    scheduling point (the blend the vertex-controller file and the LPV verification use).
    """
    if len(systems) != len(weights):
        raise ValueError(f"{len(systems)} systems but {len(weights)} weights")
    return StateSpace(*(sum(w * getattr(system, name) for w, system in zip(weights, systems))
                        for name in ("A", "B", "C", "D")))
