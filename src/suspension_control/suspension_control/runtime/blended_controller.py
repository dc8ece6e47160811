"""The polytopic (LPV) H-infinity controller at run time: blended discrete vertices.

With the vertex weights alpha (sum 1, from the polytope formula) the controller is

    x[k+1]     = A_d(alpha) x[k] + B_d(alpha) y[k]
    u_hinf[k]  = C_d(alpha) x[k] + D_d(alpha) y[k]
    S(alpha)   = sum_i alpha_i [A_di B_di; C_di D_di]

with y the measurements named by the file's ``inputs``, in that order (the deflection
z_def [m] alone for a version-1 file; e.g. ``[z_def, z_s'']`` [m, m/s^2]) and u_hinf [N].
An LTI controller is the one-vertex case (alpha = [1]).

The blend is never formed as a matrix: S(alpha) [x; y] = sum_i alpha_i (S_i [x; y]),
computed by a function generated at load time with the vertex coefficients as constants
(:func:`compile_blend`, about 8 us per update in the 1 kHz loop for two 6th-order
vertices with one input).

Saturation: when the force applied differs from the force the controller asked for,
the state update is corrected by the output mismatch, ``x[k+1] += g (u_applied - u_hinf)``,
so that the state follows the force actually applied instead of winding up (three modes):

``conditioned``
    Hanus et al. (1987): g = B / D, i.e. x[k+1] is what the "realizable" measurement
    y_r with C x + D y_r = u_applied would give. Exactly consistent with the applied
    force, but the state then runs on the dynamics A - B C / D, whose eigenvalues are the
    controller's zeros: only for a minimum-phase controller with D != 0
    (:func:`conditioning_check`). The H-infinity controllers of this project are
    non-minimum phase, so they do not qualify. With several inputs the realizable
    measurement is not unique; the one used changes the deflection only (the other
    inputs as measured): g = B_def / D_def, the deflection columns, and the zeros are
    those of the channel z_def -> u_hinf. Not the acceleration channel: its D_d entry is
    only the Tustin image ``C (I - A T/2)^-1 B T/2`` of a strictly proper path, so B / D
    there would be a large, badly conditioned gain. Not applicable without a
    ``deflection_m`` input.
``observer``
    The observer form of anti-windup (Astrom and Wittenmark): g = L, the steady-state
    Kalman gain of the controller's own (A, C), every state equally uncertain
    (Q = tr(B B^T) / n I) and a trusted output (R = 0.01 D D^T): the sizes that unit
    noise on every input (in its SI unit) would give; for one input R = 0.01 D^2. It
    needs only (A, C), whatever the inputs. A Kalman gain is
    stabilizing: A - L C is Schur at every vertex, and the blend L(alpha) = sum alpha_i L_i
    is checked on a grid of alpha at load. With a constant clipped force the remaining
    mismatch between requested and applied force is the uncorrected one divided by
    ``1 + C (I - A)^-1 L``; the gain is used only when that factor exceeds 1 at every
    vertex, i.e. when it pulls the state toward consistency with the applied force.
    For the shipped files it is modest (about 1.3 for the LPV vertices, 7.5 for the LTI
    comfort design, 1.04 for the road-holding one: their non-minimum-phase zeros leave
    little room), so these controllers mostly rely on being stable themselves (all
    |eig(A_d)| < 1): their state stays bounded while the force is clipped.
``none``
    The state is updated with the true measurement only (what it would be unsaturated).

Plain Python + numpy, no ROS.
"""
from __future__ import annotations

import math
from typing import Callable, Sequence

import numpy as np

from suspension_core.controller_file import VertexControllerSet

ANTI_WINDUP_MODES = ("auto", "conditioned", "observer", "none")


def conditioning_check(vertex_set: VertexControllerSet) -> str:
    """Whether the conditioned (Hanus) update is applicable to a vertex set.

    It works on the deflection channel (see the module docstring).

    Parameters
    ----------
    vertex_set : VertexControllerSet
        The controllers (their discrete matrices are used).

    Returns
    -------
    str
        ``""`` when applicable, else the reason it is not.
    """
    inputs = tuple(vertex_set.inputs)
    if "deflection_m" not in inputs:
        return f"the controller has no deflection_m input (inputs: {', '.join(inputs)})"
    column = inputs.index("deflection_m")
    signs = set()
    for index, vertex in enumerate(vertex_set.vertices):
        d = vertex.discrete
        d_value = float(np.asarray(d.D, dtype=float).reshape(-1)[column])
        # Relative to the largest output the state alone can produce per unit of state.
        scale = max(1e-300, float(np.abs(np.asarray(d.C, dtype=float)).max(initial=0.0)))
        if not math.isfinite(d_value) or abs(d_value) <= 1e-9 * scale:
            return f"vertex {index}: D_d is (nearly) zero, the controller is strictly proper"
        signs.add(d_value > 0.0)
        a = np.asarray(d.A, dtype=float)
        if a.size == 0:
            continue
        b = np.asarray(d.B, dtype=float).reshape(a.shape[0], -1)[:, column:column + 1]
        c = np.asarray(d.C, dtype=float).reshape(1, -1)
        radius = float(np.max(np.abs(np.linalg.eigvals(a - b @ c / d_value))))
        if not radius < 1.0:
            return f"vertex {index}: conditioned dynamics A - B C / D unstable (spectral radius {radius:.4g})"
    if len(signs) > 1:
        return "D_d changes sign between vertices, so D_d(alpha) can be zero inside the polytope"
    return ""


def observer_gains(vertex_set: VertexControllerSet) -> tuple[np.ndarray | None, str]:
    """Observer anti-windup gains L_i, shape (n_vertices, n), and "" ; or (None, reason).

    L_i = A P C^T (C P C^T + R)^-1 with P from the discrete Riccati equation of (A_i, C_i),
    Q = tr(B_i B_i^T) / n I and R = 0.01 D_i D_i^T (floored for D = 0), any number of
    inputs. Checked: the DC
    mismatch factor 1 + C (I - A)^-1 L > 1 at every vertex, and A(alpha) - L(alpha) C(alpha)
    Schur on 21 points of every edge of alpha.
    """
    import scipy.linalg

    gains, mats = [], []
    for index, vertex in enumerate(vertex_set.vertices):
        d = vertex.discrete
        a = np.asarray(d.A, dtype=float)
        n = a.shape[0] if a.size else 0
        if n == 0:
            return None, "static controller: no state to correct"
        b = np.asarray(d.B, dtype=float).reshape(n, -1)
        c = np.asarray(d.C, dtype=float).reshape(1, -1)
        dd = np.asarray(d.D, dtype=float).reshape(-1)
        q = max(float(np.sum(b * b)) / n, 1e-300) * np.eye(n)
        r = np.array([[max(0.01 * float(dd @ dd), 1e-12 * float(np.sum((c @ b) ** 2)), 1e-300)]])
        try:
            p = scipy.linalg.solve_discrete_are(a.T, c.T, q, r)
            gain = a @ p @ c.T @ np.linalg.inv(c @ p @ c.T + r)
            dc_factor = 1.0 + float((c @ np.linalg.solve(np.eye(n) - a, gain))[0, 0])
        except (np.linalg.LinAlgError, ValueError) as exc:
            return None, f"vertex {index}: no stabilizing observer gain ({exc})"
        if not dc_factor > 1.0:
            return None, f"vertex {index}: the observer gain would not reduce the mismatch (factor {dc_factor:.3g})"
        gains.append(gain.ravel())
        mats.append((a, c))
    gains_array = np.array(gains)
    n_vertices = len(mats)
    edges = [(0, 0)] if n_vertices == 1 else [(i, j) for i in range(n_vertices) for j in range(i + 1, n_vertices)]
    for i, j in edges:
        for t in np.linspace(0.0, 1.0, 21):
            a = (1 - t) * mats[i][0] + t * mats[j][0]
            c = (1 - t) * mats[i][1] + t * mats[j][1]
            gain = ((1 - t) * gains_array[i] + t * gains_array[j]).reshape(-1, 1)
            radius = float(np.max(np.abs(np.linalg.eigvals(a - gain @ c))))
            if not radius < 1.0:
                return None, f"blend of vertices {i}, {j} at t = {t:.2f}: A - L C not stable (radius {radius:.4g})"
    return gains_array, ""


def choose_anti_windup(vertex_set: VertexControllerSet, mode: str) -> tuple[str, np.ndarray | None, str]:
    """Resolve an anti-windup mode for a vertex set.

    Returns
    -------
    (mode, gains, note)
        The mode used (``conditioned``, ``observer`` or ``none``), the observer gains
        (observer mode only) and a note saying why.

    Raises
    ------
    ValueError
        ``conditioned`` or ``observer`` asked for but not applicable (the reason).
    """
    if mode not in ANTI_WINDUP_MODES:
        raise ValueError(f"unknown anti-windup mode {mode!r} (known: {', '.join(ANTI_WINDUP_MODES)})")
    if mode == "none":
        return "none", None, "anti-windup: none (asked for)"
    hanus_reason = conditioning_check(vertex_set)
    if mode == "conditioned" or (mode == "auto" and not hanus_reason):
        if hanus_reason:
            raise ValueError(f"conditioned update not applicable: {hanus_reason}")
        return "conditioned", None, "anti-windup: conditioned (Hanus)"
    gains, observer_reason = observer_gains(vertex_set)
    if gains is None:
        if mode == "observer":
            raise ValueError(f"observer anti-windup not applicable: {observer_reason}")
        return "none", None, f"anti-windup: none ({hanus_reason}; {observer_reason})"
    note = "anti-windup: observer" + (f" (Hanus not applicable: {hanus_reason})" if hanus_reason else "")
    return "observer", gains, note


def _unpack(names: Sequence[str], source: str) -> str:
    """The line unpacking ``source`` into ``names`` (a one-element tuple needs its comma)."""
    return "    " + ", ".join(names) + (", = " if len(names) == 1 else " = ") + source


def compile_blend(blocks: Sequence[np.ndarray]) -> Callable:
    """A Python function computing ``sum_i alpha_i [A_i B_i; C_i D_i] [x; y]``.

    The coefficients are written into the function's code as float literals (exact: the
    ``repr`` of a float round-trips), so one call is a few hundred float operations with
    no indexing, no loops and no numpy dispatch. Zero coefficients are left out, and a
    state row equal at every vertex is computed once (the weights sum to 1), as in an
    output-blended file (docs/design.md "LPV controller"), where only C and D differ.
    Measured in a 1 kHz sleeping loop, where caches are cold at every update: about 8 us
    for two 6th-order vertices, against about 35 us for the same with two numpy products
    (and 20 us with Python lists).

    Parameters
    ----------
    blocks : sequence of numpy.ndarray
        ``[[A_i, B_i], [C_i, D_i]]`` per vertex, each (n+1) x (n+m) for n states and m
        inputs (m = the number of columns minus n).

    Returns
    -------
    callable
        ``blend(x, y, alpha) -> (x_next, u, u_state)`` with ``x`` a sequence of n floats,
        ``y`` a float for one input and a sequence of m floats otherwise, ``alpha`` a
        sequence of one weight per vertex; ``x_next`` is a new list, ``u`` the output and
        ``u_state = C(alpha) x`` its part from the state.
    """
    n = blocks[0].shape[0] - 1
    m = blocks[0].shape[1] - n
    inputs = ["y"] if m == 1 else [f"y{j}" for j in range(m)]
    names = [f"x{j}" for j in range(n)] + inputs
    lines = ["def blend(x, y, alpha):"]
    if n:
        lines.append(_unpack(names[:n], "x"))
    if m > 1:
        lines.append(_unpack(inputs, "y"))
    lines.append(_unpack([f"a{v}" for v in range(len(blocks))], "alpha"))
    for i in range(n + 1):
        columns = range(n + m) if i < n else range(n)  # output row: the state part C x first

        def products(block: np.ndarray) -> str:
            # Zero coefficients are left out (an output-blended file's A is block-diagonal).
            return " + ".join(f"{float(block[i, j])!r} * {names[j]}" for j in columns if block[i, j] != 0.0) or "0.0"

        if i < n and all(np.array_equal(block[i], blocks[0][i]) for block in blocks[1:]):
            # A row shared by every vertex (the vertex weights sum to 1): computed once.
            lines.append(f"    o{i} = {products(blocks[0])}")
            continue
        lines.append(f"    o{i} = " + " + ".join(f"a{v} * ({products(block)})" for v, block in enumerate(blocks)))
    direct = " + ".join(
        "(" + " + ".join(f"a{v} * {float(block[n, n + j])!r}" for v, block in enumerate(blocks)) + f") * {name}"
        for j, name in enumerate(inputs))
    lines.append("    return [" + ", ".join(f"o{i}" for i in range(n)) + f"], o{n} + {direct}, o{n}")
    namespace: dict = {}
    exec(compile("\n".join(lines), "<blended controller>", "exec"), namespace)  # noqa: S102 - floats only
    return namespace["blend"]


class BlendedController:
    """Discrete vertex controllers blended by alpha, with their common state.

    Parameters
    ----------
    vertex_set : VertexControllerSet
        The controllers; their discrete matrices are used (the file's inputs, 1 output).
    anti_windup : str
        ``"conditioned"``, ``"observer"`` or ``"none"`` (see the module docstring); the
        caller resolves it with :func:`choose_anti_windup`.
    observer_gain : numpy.ndarray, optional
        The observer gains L_i, shape (n_vertices, n), for ``"observer"``.
    """

    def __init__(self, vertex_set: VertexControllerSet, anti_windup: str = "none",
                 observer_gain: np.ndarray | None = None) -> None:
        inputs = tuple(vertex_set.inputs)
        m = len(inputs)
        # The conditioned update works on the deflection channel (module docstring).
        column = inputs.index("deflection_m") if "deflection_m" in inputs else None
        blocks = []
        b_rows = []
        d_values = []
        order = None
        for index, vertex in enumerate(vertex_set.vertices):
            d = vertex.discrete
            a = np.asarray(d.A, dtype=float)
            a = a.reshape(0, 0) if a.size == 0 else a
            n = a.shape[0]
            if order is None:
                order = n
            if n != order:
                raise ValueError(f"vertex {index}: order {n} differs from vertex 0 ({order})")
            b = np.asarray(d.B, dtype=float).reshape(n, m)
            c = np.asarray(d.C, dtype=float).reshape(1, n)
            dd = np.asarray(d.D, dtype=float).reshape(1, m)
            blocks.append(np.block([[a, b], [c, dd]]))
            if column is not None:
                b_rows.append([float(v) for v in b[:, column]])
                d_values.append(float(dd[0, column]))
        if order is None:
            raise ValueError("the vertex set has no vertices")
        if anti_windup not in ("conditioned", "observer", "none"):
            raise ValueError(f"anti_windup must be conditioned, observer or none, got {anti_windup!r}")
        if anti_windup == "observer" and observer_gain is None:
            raise ValueError("the observer anti-windup needs its gains (choose_anti_windup)")
        if anti_windup == "conditioned" and column is None:
            raise ValueError("the conditioned anti-windup needs a deflection_m input")
        self.order = order
        self.n_vertices = len(blocks)
        #: The input names, in the order :meth:`output` takes the measurements.
        self.inputs = inputs
        self.anti_windup = anti_windup
        self._blend = compile_blend(blocks)
        self._b_rows = b_rows
        self._d_values = d_values
        self._observer_rows = ([[float(v) for v in row] for row in
                                np.asarray(observer_gain, dtype=float).reshape(len(blocks), order)]
                               if observer_gain is not None else None)
        self._x = [0.0] * order
        self._next = [0.0] * order
        self._alpha: Sequence[float] = (1.0,) * self.n_vertices
        #: C(alpha) x[k] of the latest :meth:`output` [N]: the output's part from the state.
        self.state_output = 0.0

    @property
    def state(self) -> np.ndarray:
        """The controller state x[k] (a copy)."""
        return np.array(self._x, dtype=float)

    def set_state(self, state: Sequence[float]) -> None:
        """Set x[k] (for example to carry the state over to a re-tuned schedule)."""
        values = [float(v) for v in np.asarray(state, dtype=float).reshape(self.order)]
        self._x = values

    def reset(self) -> None:
        """Zero the state."""
        self._x = [0.0] * self.order
        self._next = [0.0] * self.order

    def output(self, alpha: Sequence[float], measurement: float | Sequence[float]) -> float:
        """u_hinf[k] for x[k] and y[k]; prepares x[k+1] (applied by :meth:`commit`).

        Parameters
        ----------
        alpha : sequence of float
            Vertex weights, one per vertex, sum 1.
        measurement : float or sequence of float
            y[k], the measurements of :attr:`inputs` in that order: a float for one
            input (e.g. the deflection [m]), a sequence otherwise.

        Returns
        -------
        float
            u_hinf[k] [N]; NaN if the state or output is not finite.
        """
        self._alpha = alpha
        self._next, u, self.state_output = self._blend(self._x, measurement, alpha)
        return u if u - u == 0.0 else math.nan  # u - u is NaN for an infinite or NaN u

    def commit(self, applied_output: float, requested_output: float) -> bool:
        """Advance the state to x[k+1], corrected by the output mismatch if enabled.

        Parameters
        ----------
        applied_output : float
            u_hinf actually applied [N] (after saturation).
        requested_output : float
            u_hinf returned by :meth:`output` [N].

        Returns
        -------
        bool
            False when the new state is not finite (the caller treats it as a
            diverged controller and resets it).
        """
        nxt = self._next
        if applied_output != requested_output and self.anti_windup != "none":
            mismatch = applied_output - requested_output
            alpha = self._alpha
            if self.anti_windup == "conditioned":
                rows = self._b_rows
                mismatch /= sum(a * d for a, d in zip(alpha, self._d_values))
            else:
                rows = self._observer_rows
            for i in range(self.order):
                nxt[i] += mismatch * sum(a * row[i] for a, row in zip(alpha, rows))
        self._x = nxt
        return math.isfinite(sum(nxt))
