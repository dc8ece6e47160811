"""Quarter-car vehicle parameters, loaded from a vehicle YAML file in ``config/vehicle/``.

One definition of the car, shared by the plant backends (this package) and the
controller design and runtime (``suspension_control``). Plain Python, no ROS.
"""
from __future__ import annotations

import math
import os
import stat
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml


class ConfigError(ValueError):
    """A configuration file or field is invalid; the message names the file and field."""

    def __init__(self, source: str | Path, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{source}: field '{field}': {problem}")


@dataclass(frozen=True)
class VehicleParameters:
    """Linearized quarter-car parameters, SI units.

    Attributes
    ----------
    sprung_mass_kg, unsprung_mass_kg : float
        m_s and m_us.
    spring_stiffness_n_m, damping_n_s_m : float
        k and c of the suspension, referred to the wheel.
    tire_stiffness_n_m : float
        k_t, radial tire stiffness.
    deflection_min_m, deflection_max_m : float
        Travel bounds of z_def from static equilibrium (min < 0 < max).
    gravity_m_s2 : float
        Gravitational acceleration.
    """

    name: str = "renault_scenic"
    sprung_mass_kg: float = 315.0
    unsprung_mass_kg: float = 37.5
    spring_stiffness_n_m: float = 29500.0
    damping_n_s_m: float = 1500.0
    tire_stiffness_n_m: float = 208000.0
    deflection_min_m: float = -0.09
    deflection_max_m: float = 0.05
    gravity_m_s2: float = 9.81

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (for YAML files and design hashes)."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | Path = "<mapping>") -> "VehicleParameters":
        """Validate and build from a mapping (the ``vehicle:`` block of a YAML file)."""
        if not isinstance(data, Mapping):
            raise ConfigError(source, "vehicle", f"expected a mapping, got {type(data).__name__}")
        known = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(source, f"vehicle.{unknown[0]}", f"unknown field (known: {', '.join(sorted(known))})")
        values: dict[str, Any] = {}
        for name in known:
            if name not in data:
                continue
            value = data[name]
            if name == "name":
                values[name] = str(value)
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(source, f"vehicle.{name}", f"expected a finite number, got {value!r}")
            values[name] = float(value)
        params = cls(**values)
        for name in ("sprung_mass_kg", "unsprung_mass_kg", "spring_stiffness_n_m", "damping_n_s_m",
                     "tire_stiffness_n_m", "gravity_m_s2"):
            if getattr(params, name) <= 0.0:
                raise ConfigError(source, f"vehicle.{name}", f"must be > 0, got {getattr(params, name)}")
        if not params.deflection_min_m < 0.0 < params.deflection_max_m:
            raise ConfigError(source, "vehicle.deflection_min_m",
                              "travel bounds must satisfy deflection_min_m < 0 < deflection_max_m, got "
                              f"[{params.deflection_min_m}, {params.deflection_max_m}]")
        return params


#: Largest YAML file the project reads (params, scenario, vehicle, design and controller
#: files). The biggest shipped one, the order-18 LPV controller file, is 23.5 kB: 512 KiB
#: leaves room for controllers of about three times its order. The C loader reads 512 KiB
#: of controller matrices in about 0.1 s; the slowest such file (a list of 260,000 one-digit
#: numbers) takes about 2.5 s, under the controller's default load_timeout_s.
MAX_YAML_FILE_BYTES = 512 * 1024
#: Nodes that YAML aliases (``*name``) may add to a document by expansion. Shipped files
#: use none; a few ``<<: *defaults`` merges stay far below, while a 400-byte "billion laughs"
#: file (9 levels of 9 aliases: 4e8 nodes) is refused before anything is built from it.
MAX_YAML_ALIAS_NODES = 10_000

# The C (libyaml) loader where PyYAML was built with it: about 3 times faster.
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _file_kind(mode: int) -> str:
    for test, kind in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def _read_bounded(path: Path) -> bytes:
    """The bytes of the regular file ``path``, at most :data:`MAX_YAML_FILE_BYTES`."""
    # O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused just below).
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise ConfigError(path, "<file>", f"cannot read: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(path, "<file>", f"not a regular file ({_file_kind(info.st_mode)})")
        limit = MAX_YAML_FILE_BYTES
        if info.st_size > limit:
            raise ConfigError(path, "<file>", f"{info.st_size} bytes, above the limit of {limit} bytes "
                                              "(MAX_YAML_FILE_BYTES)")
        chunks, total = [], 0
        while True:  # read to the end, but never past the limit (the file may grow meanwhile)
            chunk = os.read(fd, min(1 << 16, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:
                raise ConfigError(path, "<file>", f"grew above the limit of {limit} bytes while being read")
        return b"".join(chunks)
    except OSError as exc:
        raise ConfigError(path, "<file>", f"cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def _node_children(node: yaml.Node) -> list:
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    if isinstance(node, yaml.SequenceNode):
        return node.value
    return []


def _has_shared_nodes(root: yaml.Node) -> bool:
    """True when a node is reached twice (an alias): a plain tree, the usual case, is checked in one walk."""
    seen = {id(root)}
    stack = [root]
    scalar = yaml.ScalarNode
    while stack:
        node = stack.pop()
        if type(node) is scalar:
            continue
        for child in _node_children(node):
            key = id(child)
            if key in seen:
                return True
            seen.add(key)
            if type(child) is not scalar:
                stack.append(child)
    return False


def _check_alias_expansion(root: yaml.Node, path: Path) -> None:
    """Refuse a node graph whose aliases expand it by more than :data:`MAX_YAML_ALIAS_NODES`.

    Counts the nodes of the document as every consumer walks it (an aliased node once per
    reference), with each distinct node visited once, so a bomb costs no more than its size.
    """
    if not _has_shared_nodes(root):
        return
    expanded: dict[int, int] = {}  # id(node) -> nodes of its expansion
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:  # depth first, iterative (no recursion limit), each distinct node expanded once
        node, finished = stack.pop()
        key = id(node)
        if finished:
            on_path.discard(key)
            expanded[key] = 1 + sum(expanded[id(child)] for child in _node_children(node))
            continue
        if key in expanded:
            continue
        if key in on_path:
            raise ConfigError(path, "<yaml>", "recursive YAML alias (a node that contains itself)")
        on_path.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in _node_children(node) if id(child) not in expanded)
    if expanded[id(root)] > len(expanded) + MAX_YAML_ALIAS_NODES:
        raise ConfigError(path, "<yaml>", f"YAML aliases expand the document beyond the limit of "
                                          f"{MAX_YAML_ALIAS_NODES} added nodes (MAX_YAML_ALIAS_NODES)")


def load_yaml_file(path: str | Path) -> Any:
    """Read a YAML file, with bounds; refusals and errors are a :class:`ConfigError`.

    The project's one YAML loader. Refused, naming the file: anything but a regular file
    (a folder, a FIFO, ``/dev/zero``), a file above :data:`MAX_YAML_FILE_BYTES`, text that
    is not UTF-8, malformed YAML (line and column), aliases that would expand the document
    by more than :data:`MAX_YAML_ALIAS_NODES` nodes, or a recursive alias. Nothing is
    constructed from a refused document, so a refusal costs about the time to parse the
    file.
    """
    path = Path(path)
    raw = _read_bounded(path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(path, "<file>", f"not UTF-8 text (byte {exc.start})") from None
    loader = _YAML_LOADER(text)
    try:
        node = loader.get_single_node()
        if node is None:  # an empty document
            return None
        _check_alias_expansion(node, path)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(path, "<yaml>", f"malformed YAML{where}: {getattr(exc, 'problem', None) or exc}") from None
    except RecursionError:  # the pure-Python loader on a deeply nested document
        raise ConfigError(path, "<yaml>", "nested too deeply") from None
    finally:
        loader.dispose()


def load_vehicle(path: str | Path) -> VehicleParameters:
    """Load :class:`VehicleParameters` from the ``vehicle:`` block of a YAML file."""
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or "vehicle" not in data:
        raise ConfigError(path, "vehicle", "missing top-level 'vehicle:' block")
    return VehicleParameters.from_mapping(data["vehicle"], source=path)


def resolve_path(path: str | Path, base_dirs: "list[Path] | tuple[Path, ...]" = (), *,
                 source: str | Path = "<parameters>", field: str = "path") -> Path:
    """Find a configuration file given by a possibly relative path.

    An absolute path is used as is. A relative one is tried against each of
    ``base_dirs`` in order, then the current directory, then ``$SUSPENSION_ROOT`` (the
    repository root, set by ``ros2_ws/env.sh``), so that paths in parameter files may be
    written relative to the repository root.

    Raises
    ------
    ConfigError
        No candidate exists; the message names ``source`` and ``field`` and the places tried.
    """
    candidate = Path(os.path.expanduser(str(path)))
    if candidate.is_absolute():
        if candidate.exists():
            return candidate
        raise ConfigError(source, field, f"file not found: {candidate}")
    roots = [Path(d) for d in base_dirs] + [Path.cwd()]
    if os.environ.get("SUSPENSION_ROOT"):
        roots.append(Path(os.environ["SUSPENSION_ROOT"]))
    tried: list[str] = []
    for root in roots:
        if str(root) in tried:
            continue
        full = root / candidate
        if full.exists():
            return full.resolve()
        tried.append(str(root))
    raise ConfigError(source, field, f"file not found: {str(path)!r} (relative to {', '.join(tried)})")
