"""The vertex-controller file: a versioned YAML format (docs/controller-file.md).

One file holds the controllers of a polytopic LPV design (``2**n`` vertices) or of an
LTI design (one vertex, no scheduling parameter), each in continuous and discrete form,
with everything needed to check and reproduce it. The controllers' inputs are named
measurements (``inputs``, version 2; a version-1 file has the deflection alone). Writing
is atomic (temp file then ``os.replace``) and always writes version 2; loading checks
every field and fails with a :class:`ControllerFileError` naming the file and the field.

Plain Python + numpy, no ROS.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from suspension_core.discretize import METHODS, discretize, sampled_loop, spectral_radius
from suspension_core.errors import ConfigError
from suspension_core.fields import finite_number
from suspension_core.linear_models import CONTROLLER_INPUTS, controller_loop, measured_rows, quarter_car
from suspension_core.polytope import blend_systems, polytope_weights, vertex_coordinates
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters
from suspension_core.yaml_io import load_yaml_file

FORMAT_NAME = "suspension_control/vertex_controllers"
#: The version :func:`save_vertex_controllers` writes (2: the ``inputs`` list).
FORMAT_VERSION = 2
#: Versions :func:`load_vertex_controllers` reads. Version 1 has no ``inputs``: its one input is z_def.
READABLE_VERSIONS: tuple[int, ...] = (1, 2)
#: The inputs of a version-1 file, and the default of :class:`VertexControllerSet`.
DEFLECTION_ONLY: tuple[str, ...] = ("deflection_m",)
#: Metadata entries that are design inputs: they enter the design hash.
HASHED_METADATA_KEYS: tuple[str, ...] = ("vehicle", "weights", "scheduling", "synthesis")
#: Relative tolerance between the stored discrete matrices and a fresh discretization.
DISCRETE_RTOL = 1e-6


class ControllerFileError(ConfigError):
    """A vertex-controller file or object is invalid. ``str()`` names the file and the field.

    The project's :class:`~suspension_core.errors.ConfigError` for controller files.

    Attributes
    ----------
    path : str
        The file (or ``"<object>"`` when saving an invalid object); also ``source``.
    field : str
        The offending field, e.g. ``vertices[1].discrete.A``.
    problem : str
        What is wrong, in words.
    """

    @property
    def path(self) -> str:
        return self.source


@dataclass(frozen=True)
class ControllerVertex:
    """One vertex controller.

    Attributes
    ----------
    coordinates : numpy.ndarray
        Scheduling-parameter values at this vertex, shape ``(n_params,)``.
    continuous : StateSpace
        The synthesized continuous-time controller.
    discrete : StateSpace
        Its discretization for ``sample_time_s`` with ``discretization``.
    """

    coordinates: np.ndarray
    continuous: StateSpace
    discrete: StateSpace


@dataclass(frozen=True)
class VertexControllerSet:
    """A set of vertex controllers and the design they come from.

    Vertex ``i`` sits at ``bounds[j, 0]`` when bit ``j`` of ``i`` is 0 and at
    ``bounds[j, 1]`` when it is 1. The force applied is ``u = u_hinf - c0 z_def'``.
    The controller inputs ``y`` are the measurements named by ``inputs`` (names of
    :data:`~suspension_core.linear_models.CONTROLLER_INPUTS`), in the order of the
    columns of B and D; the default is the deflection alone (a version-1 file).
    """

    name: str
    parameter_names: tuple[str, ...]
    bounds: np.ndarray
    vertices: tuple[ControllerVertex, ...]
    sample_time_s: float
    discretization: str
    c0_n_s_per_m: float
    gamma: float
    design_hash: str
    metadata: dict = field(default_factory=dict)
    inputs: tuple[str, ...] = DEFLECTION_ONLY

    @property
    def n_params(self) -> int:
        return len(self.parameter_names)

    @property
    def n_inputs(self) -> int:
        return len(self.inputs)

    @property
    def n_states(self) -> int:
        return int(self.vertices[0].continuous.A.shape[0])

    def blended(self, rho: np.ndarray | Sequence[float] = (), form: str = "discrete") -> StateSpace:
        """The controller frozen at ``rho``: ``sum_i alpha_i(rho) [A_i B_i; C_i D_i]``.

        Parameters
        ----------
        rho : array-like
            Scheduling values, shape ``(n_params,)`` (clipped to the bounds); ``()`` for LTI.
        form : {"discrete", "continuous"}
            Which matrices to blend (the runtime blends the discrete ones).

        Returns
        -------
        StateSpace
            B and D with one column per entry of :attr:`inputs`.
        """
        alpha = polytope_weights(np.asarray(rho, dtype=float), self.bounds)
        return blend_systems([getattr(v, form) for v in self.vertices], alpha)

    def vehicle(self) -> VehicleParameters:
        """The nominal vehicle the controllers were designed on (from ``metadata.vehicle``)."""
        return VehicleParameters.from_mapping(self.metadata["vehicle"])


def design_hash(metadata: Mapping[str, Any], sample_time_s: float, discretization: str, c0_n_s_per_m: float,
                inputs: Sequence[str] = DEFLECTION_ONLY) -> str:
    """SHA-256 of the design inputs (canonical JSON of the hashed metadata and the sampling).

    Parameters
    ----------
    metadata : Mapping
        Must hold the keys of :data:`HASHED_METADATA_KEYS` (missing ones hash as null).
    sample_time_s, discretization, c0_n_s_per_m
        The file-level design inputs.
    inputs : sequence of str
        The controller inputs, in order. Hashed as the entry ``inputs`` except for the
        deflection alone, which hashes as before the entry existed: a version-1 file keeps
        its hash, read and written again as version 2.

    Returns
    -------
    str
        ``"sha256:<hex>"``.
    """
    hashed = {key: metadata.get(key) for key in HASHED_METADATA_KEYS}
    hashed["sample_time_s"] = float(sample_time_s)
    hashed["discretization"] = str(discretization)
    hashed["c0_n_s_per_m"] = float(c0_n_s_per_m)
    if tuple(inputs) != DEFLECTION_ONLY:
        hashed["inputs"] = list(inputs)
    text = json.dumps(_plain(hashed), sort_keys=True, separators=(",", ":"), allow_nan=True)
    return "sha256:" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def load_vertex_controllers(path: str | Path, *, check_stability: bool = True) -> VertexControllerSet:
    """Load and check a vertex-controller file.

    Parameters
    ----------
    path : str or Path
        The YAML file.
    check_stability : bool
        Also check that every vertex controller stabilizes the nominal car (continuous loop,
        and the loop sampled at ``sample_time_s`` with the discrete controller).

    Returns
    -------
    VertexControllerSet

    Raises
    ------
    ControllerFileError
        Naming the file and the field: unreadable file, malformed YAML, wrong format or
        version, missing field, bad ``inputs`` (not a non-empty list of distinct known
        names; ``inputs[i]`` for one entry), wrong shape (B and D need one column per
        input), non-finite value, vertex coordinates not in vertex order, discrete matrices
        that do not match the sample time and method, design hash mismatch, or an unstable
        vertex closed loop.

    Notes
    -----
    A version-1 file (no ``inputs``) loads with ``inputs = ("deflection_m",)``. The inputs
    need not include ``deflection_m``: the schedule, the input checks, the fail-safe law
    and the ``-c0 z_def'`` term take the deflection and its rate from the measurement
    itself, not from the controller's inputs (only the ``conditioned`` anti-windup needs
    a deflection input, and says so).
    """
    path = Path(path)
    try:
        data = load_yaml_file(path)
    except ConfigError as exc:
        raise ControllerFileError(path, exc.field, exc.problem) from exc
    controllers = _parse(data, path)
    _validate(controllers, path, check_stability=check_stability)
    return controllers


def save_vertex_controllers(controllers: VertexControllerSet, path: str | Path) -> None:
    """Check ``controllers`` (stability included) and write them atomically to ``path``.

    The file is written to a temporary file in the same folder and moved into place with
    ``os.replace``, so a reader never sees a partial file and a failed check leaves any
    existing file untouched.

    Raises
    ------
    ControllerFileError
        When the object is invalid (field named, path ``<object>``) or was produced by a
        solver run that did not end optimal (``metadata.solver_status``).
    """
    path = Path(path)
    status = controllers.metadata.get("solver_status", "optimal")
    if status != "optimal":
        raise ControllerFileError(path, "metadata.solver_status",
                                  f"solver status is {status!r}, not 'optimal': refusing to write the result")
    _validate(controllers, "<object>", check_stability=True)
    text = dump_vertex_controllers(controllers)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        try:
            os.unlink(tmp_name)
        except FileNotFoundError:
            pass
        raise


def dump_vertex_controllers(controllers: VertexControllerSet) -> str:
    """The YAML text of a vertex-controller file (floats written with full precision)."""
    doc = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": controllers.name,
        "inputs": _FlowList(controllers.inputs),
        "parameter_names": list(controllers.parameter_names),
        "bounds": _FlowList([_FlowList(row) for row in _plain(np.asarray(controllers.bounds).reshape(-1, 2))]),
        "sample_time_s": float(controllers.sample_time_s),
        "discretization": controllers.discretization,
        "c0_n_s_per_m": float(controllers.c0_n_s_per_m),
        "gamma": float(controllers.gamma),
        "design_hash": controllers.design_hash,
        "n_states": controllers.n_states,
        "vertices": [
            {
                "coordinates": _FlowList(_plain(vertex.coordinates)),
                "continuous": _matrices_doc(vertex.continuous),
                "discrete": _matrices_doc(vertex.discrete),
            }
            for vertex in controllers.vertices
        ],
        "metadata": _plain(controllers.metadata),
    }
    signals = ", ".join(f"{name} [{CONTROLLER_INPUTS[name].unit}]" if name in CONTROLLER_INPUTS else name
                        for name in controllers.inputs)
    header = (f"# Vertex-controller file ({FORMAT_NAME} v{FORMAT_VERSION}), see docs/controller-file.md.\n"
              f"# Controller inputs y = [{signals}], output u_hinf [N]; applied force u = u_hinf - c0 z_def'.\n")
    return header + yaml.dump(doc, Dumper=_Dumper, sort_keys=False, width=4096, allow_unicode=True)


# ----------------------------------------------------------------------------- internals


class _FlowList(list):
    """A list written in YAML flow style (one matrix row per line)."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_FlowList, lambda dumper, data: dumper.represent_sequence(
    "tag:yaml.org,2002:seq", data, flow_style=True))


def _matrices_doc(matrices: StateSpace) -> dict[str, Any]:
    return {name: _FlowList([_FlowList(row) for row in _plain(np.atleast_2d(getattr(matrices, name)))])
            for name in ("A", "B", "C", "D")}


def _plain(value: Any) -> Any:
    """Convert numpy scalars/arrays and tuples to plain Python for YAML and JSON."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()] if value.ndim else _plain(value.item())
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer,)) and not isinstance(value, bool):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _require(data: Mapping[str, Any], key: str, path: Path, prefix: str = "") -> Any:
    if key not in data:
        raise ControllerFileError(path, prefix + key, "missing")
    return data[key]


def _number(value: Any, path: Path, name: str) -> float:
    try:
        return finite_number(value, path, name)
    except ConfigError as exc:
        raise ControllerFileError(path, name, exc.problem) from None


def _matrix(value: Any, path: Path, name: str) -> np.ndarray:
    if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
        raise ControllerFileError(path, name, "expected a matrix written as a list of rows")
    if len({len(row) for row in value}) > 1:
        raise ControllerFileError(path, name, "rows have different lengths")
    for row in value:
        for entry in row:
            if isinstance(entry, bool) or not isinstance(entry, (int, float)):
                raise ControllerFileError(path, name, f"expected numbers, got {entry!r}")
    cols = len(value[0]) if value else 0
    return np.array(value, dtype=float).reshape(len(value), cols)


def _parse(data: Any, path: Path) -> VertexControllerSet:
    if not isinstance(data, Mapping):
        raise ControllerFileError(path, "<file>", "expected a YAML mapping at the top level")
    fmt = _require(data, "format", path)
    if fmt != FORMAT_NAME:
        raise ControllerFileError(path, "format", f"expected {FORMAT_NAME!r}, got {fmt!r}")
    version = _require(data, "version", path)
    if not isinstance(version, int) or isinstance(version, bool) or version not in READABLE_VERSIONS:
        raise ControllerFileError(path, "version", f"unsupported version {version!r} (this loader reads "
                                                   f"{', '.join(map(str, READABLE_VERSIONS))})")
    if version == 1:
        if "inputs" in data:
            raise ControllerFileError(path, "inputs", "not a field of version 1 (its one input is z_def): "
                                                      "write version: 2 to name the inputs")
        inputs = DEFLECTION_ONLY
    else:
        inputs_raw = _require(data, "inputs", path)
        if not isinstance(inputs_raw, list):
            raise ControllerFileError(path, "inputs", f"expected a list of input names, got {inputs_raw!r}")
        for i, entry in enumerate(inputs_raw):
            if not isinstance(entry, str):
                raise ControllerFileError(path, f"inputs[{i}]", f"expected an input name, got {entry!r}")
        inputs = tuple(inputs_raw)
    name = _require(data, "name", path)
    if not isinstance(name, str) or not name:
        raise ControllerFileError(path, "name", "expected a non-empty string")
    names = _require(data, "parameter_names", path)
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ControllerFileError(path, "parameter_names", "expected a list of strings")
    bounds_raw = _require(data, "bounds", path)
    bounds = _matrix(bounds_raw, path, "bounds") if bounds_raw else np.zeros((0, 2))
    vertices_raw = _require(data, "vertices", path)
    if not isinstance(vertices_raw, list) or not vertices_raw:
        raise ControllerFileError(path, "vertices", "expected a non-empty list of vertices")
    vertices = []
    for i, raw in enumerate(vertices_raw):
        where = f"vertices[{i}]"
        if not isinstance(raw, Mapping):
            raise ControllerFileError(path, where, "expected a mapping with coordinates, continuous, discrete")
        coords = _require(raw, "coordinates", path, where + ".")
        if not isinstance(coords, list):
            raise ControllerFileError(path, where + ".coordinates", "expected a list of numbers")
        coordinates = np.array([_number(c, path, f"{where}.coordinates") for c in coords])
        forms = {}
        for form in ("continuous", "discrete"):
            block = _require(raw, form, path, where + ".")
            if not isinstance(block, Mapping):
                raise ControllerFileError(path, f"{where}.{form}", "expected a mapping with A, B, C, D")
            forms[form] = StateSpace(*(
                _matrix(_require(block, m, path, f"{where}.{form}."), path, f"{where}.{form}.{m}")
                for m in ("A", "B", "C", "D")))
        vertices.append(ControllerVertex(coordinates, forms["continuous"], forms["discrete"]))
    discretization = _require(data, "discretization", path)
    design = _require(data, "design_hash", path)
    if not isinstance(design, str):
        raise ControllerFileError(path, "design_hash", "expected a string")
    metadata = _require(data, "metadata", path)
    if not isinstance(metadata, Mapping):
        raise ControllerFileError(path, "metadata", "expected a mapping")
    return VertexControllerSet(
        name=name,
        parameter_names=tuple(names),
        bounds=bounds,
        vertices=tuple(vertices),
        sample_time_s=_number(_require(data, "sample_time_s", path), path, "sample_time_s"),
        discretization=str(discretization),
        c0_n_s_per_m=_number(_require(data, "c0_n_s_per_m", path), path, "c0_n_s_per_m"),
        gamma=_number(_require(data, "gamma", path), path, "gamma"),
        design_hash=design,
        metadata=dict(metadata),
        inputs=inputs,
    )


def _validate_inputs(inputs: Any, path: str | Path) -> tuple[str, ...]:
    """The ``inputs`` checks: a non-empty sequence of distinct names of ``CONTROLLER_INPUTS``."""
    if not isinstance(inputs, (tuple, list)) or not inputs:
        raise ControllerFileError(path, "inputs", f"expected a non-empty list of input names (known: "
                                                  f"{', '.join(CONTROLLER_INPUTS)}), got {inputs!r}")
    for i, name in enumerate(inputs):
        if not isinstance(name, str) or name not in CONTROLLER_INPUTS:
            raise ControllerFileError(path, f"inputs[{i}]", f"unknown input {name!r} (known: "
                                                            f"{', '.join(CONTROLLER_INPUTS)})")
        if name in inputs[:i]:
            raise ControllerFileError(path, f"inputs[{i}]", f"{name!r} is listed twice")
    return tuple(inputs)


def _validate(c: VertexControllerSet, path: str | Path, *, check_stability: bool) -> None:
    """Every check of the format, on a parsed file or on an object about to be written."""
    inputs = _validate_inputs(c.inputs, path)
    n_in = len(inputs)
    n = len(c.parameter_names)
    if len(set(c.parameter_names)) != n:
        raise ControllerFileError(path, "parameter_names", "names must be distinct")
    bounds = np.asarray(c.bounds, dtype=float)
    if bounds.size == 0 and n == 0:
        bounds = np.zeros((0, 2))
    if bounds.shape != (n, 2):
        raise ControllerFileError(path, "bounds", f"expected shape ({n}, 2) for {n} parameters, got {bounds.shape}")
    if not np.all(np.isfinite(bounds)):
        raise ControllerFileError(path, "bounds", "values must be finite")
    if n and not np.all(bounds[:, 1] > bounds[:, 0]):
        raise ControllerFileError(path, "bounds", "each row must be [min, max] with min < max")
    if len(c.vertices) != 2 ** n:
        raise ControllerFileError(path, "vertices", f"expected 2**{n} = {2 ** n} vertices, got {len(c.vertices)}")
    if not (math.isfinite(c.sample_time_s) and c.sample_time_s > 0.0):
        raise ControllerFileError(path, "sample_time_s", f"must be a positive finite number of seconds, got {c.sample_time_s}")
    if c.discretization not in METHODS:
        raise ControllerFileError(path, "discretization", f"unknown method {c.discretization!r} (known: {', '.join(METHODS)})")
    if not (math.isfinite(c.c0_n_s_per_m) and c.c0_n_s_per_m >= 0.0):
        raise ControllerFileError(path, "c0_n_s_per_m", f"must be finite and >= 0, got {c.c0_n_s_per_m}")
    if not (math.isfinite(c.gamma) and c.gamma > 0.0):
        raise ControllerFileError(path, "gamma", f"must be finite and > 0, got {c.gamma}")
    if not isinstance(c.metadata, Mapping) or "vehicle" not in c.metadata:
        raise ControllerFileError(path, "metadata.vehicle", "missing: the nominal vehicle of the design is required")
    try:
        vehicle = VehicleParameters.from_mapping(c.metadata["vehicle"], source=path)
    except ConfigError as exc:
        raise ControllerFileError(path, "metadata." + exc.field, exc.problem) from exc
    corners = vertex_coordinates(bounds)
    n_states = None
    for i, vertex in enumerate(c.vertices):
        where = f"vertices[{i}]"
        coords = np.asarray(vertex.coordinates, dtype=float).reshape(-1)
        if coords.shape != (n,) or not np.allclose(coords, corners[i], rtol=1e-12, atol=1e-12):
            raise ControllerFileError(path, where + ".coordinates",
                                      f"expected {corners[i].tolist()} (vertex order: bit j of i selects "
                                      f"bounds[j, 0] or bounds[j, 1]), got {coords.tolist()}")
        for form in ("continuous", "discrete"):
            m = getattr(vertex, form)
            nk = m.A.shape[0] if m.A.ndim == 2 else -1
            if n_states is None:
                n_states = nk
            expected = {"A": (n_states, n_states), "B": (n_states, n_in), "C": (1, n_states), "D": (1, n_in)}
            for name, shape in expected.items():
                value = np.asarray(getattr(m, name))
                if value.shape != shape:
                    raise ControllerFileError(path, f"{where}.{form}.{name}",
                                              f"expected shape {shape} (all vertices share one state dimension, "
                                              f"one column per input {', '.join(inputs)}, 1 output u_hinf), "
                                              f"got {value.shape}")
                if not np.all(np.isfinite(value)):
                    raise ControllerFileError(path, f"{where}.{form}.{name}", "contains non-finite values")
        fresh = discretize(vertex.continuous, c.sample_time_s, c.discretization)
        for name in ("A", "B", "C", "D"):
            stored, ref = np.asarray(getattr(vertex.discrete, name)), getattr(fresh, name)
            scale = max(1.0, float(np.max(np.abs(ref))) if ref.size else 1.0)
            if not np.allclose(stored, ref, rtol=DISCRETE_RTOL, atol=DISCRETE_RTOL * scale):
                raise ControllerFileError(path, f"{where}.discrete.{name}",
                                          f"does not match the {c.discretization} discretization of the continuous "
                                          f"controller at sample_time_s = {c.sample_time_s}")
    expected_hash = design_hash(c.metadata, c.sample_time_s, c.discretization, c.c0_n_s_per_m, inputs)
    if c.design_hash != expected_hash:
        raise ControllerFileError(path, "design_hash",
                                  f"does not match the design inputs in the file (expected {expected_hash}, got "
                                  f"{c.design_hash}): the file was edited or is corrupt")
    if not check_stability:
        return
    car = quarter_car(vehicle, c.c0_n_s_per_m)
    rows = measured_rows(inputs)
    for i, vertex in enumerate(c.vertices):
        where = f"vertices[{i}]"
        try:
            loop = controller_loop(vehicle, vertex.continuous, c.c0_n_s_per_m, inputs)
        except ValueError as exc:  # an algebraic loop with no solution
            raise ControllerFileError(path, f"{where}.continuous.D", str(exc)) from exc
        worst = float(np.max(np.linalg.eigvals(loop.A).real))
        if not worst < 0.0:
            raise ControllerFileError(path, f"{where}.continuous",
                                      f"closed loop on the nominal car is unstable (max Re(eig) = {worst:.4g})")
        radius = spectral_radius(sampled_loop(car, vertex.discrete, c.sample_time_s, rows).A)
        if not radius < 1.0:
            raise ControllerFileError(path, f"{where}.discrete",
                                      f"closed loop sampled at {c.sample_time_s} s is unstable "
                                      f"(spectral radius {radius:.6f})")
