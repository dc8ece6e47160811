"""Scenario files (``config/scenarios/*.yaml``): a road, a duration and optionally a payload.

Format::

    scenario:
      name: step_reference          # optional (default: file stem)
      description: "..."            # optional
      duration_s: 10.0              # simulated time; the plant stops there
      road:
        type: step                  # a key of ROAD_KINDS: flat | step | bump | pothole | sine | chirp
        time_s: 5.0                 #   | iso8608 | csv | sum; the other fields are the kind's
        height_m: -0.04
      payload:                      # optional: weight put on the chassis (suspension_core.payload)
        mass_kg: 100.0
        start_time_s: 1.0
        ramp_time_s: 2.0            # half-cosine ramp; 0: ideal step

The road models are :mod:`quarter_car_sim.roads`; this module builds them from the
``road:`` block, one builder per road kind in :data:`ROAD_KINDS` (its fields, defaults
and checks). A relative ``road.file`` (CSV) is resolved against the scenario file's
folder, then the current directory, then ``$SUSPENSION_ROOT``. Errors name the file and
the field. Plain Python, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from quarter_car_sim.roads import (ISO8608_GD_N0_M3, BumpRoad, ChirpRoad, CsvRoad, FlatRoad, Iso8608Road, PotholeRoad,
                                   Road, SineRoad, StepRoad, SumRoad)
from suspension_core.errors import ConfigError
from suspension_core.fields import REQUIRED, MappingFields
from suspension_core.paths import resolve_path
from suspension_core.payload import Payload, payload_from_mapping
from suspension_core.yaml_io import load_yaml_block

#: A road builder: the fields of a ``road:`` mapping and the folders a relative file is
#: looked up in -> the road. It reads its fields from ``fields``; unknown fields are
#: refused after it returns.
RoadBuilder = Callable[[MappingFields, list[Path]], Road]

#: Road kind (the ``type:`` of a ``road:`` block) -> its builder, in documentation order.
ROAD_KINDS: dict[str, RoadBuilder] = {}


def road_kind(name: str) -> Callable[[RoadBuilder], RoadBuilder]:
    """Register a road builder under ``name`` in :data:`ROAD_KINDS` (a decorator)."""
    def register(builder: RoadBuilder) -> RoadBuilder:
        ROAD_KINDS[name] = builder
        return builder
    return register


@road_kind("flat")
def _flat(f: MappingFields, base_dirs: list[Path]) -> Road:
    return FlatRoad(height_m=f.number("height_m", 0.0))


@road_kind("step")
def _step(f: MappingFields, base_dirs: list[Path]) -> Road:
    return StepRoad(time_s=f.number("time_s", 5.0, minimum=0.0), height_m=f.number("height_m", -0.04),
                    initial_height_m=f.number("initial_height_m", 0.0), rise_time_s=f.number("rise_time_s", 0.0, minimum=0.0))


@road_kind("bump")
def _bump(f: MappingFields, base_dirs: list[Path]) -> Road:
    return BumpRoad(height_m=f.number("height_m", 0.05), length_m=f.number("length_m", 1.0, positive=True),
                    speed_m_s=f.number("speed_m_s", 10.0, positive=True),
                    start_time_s=f.number("start_time_s", 1.0, minimum=0.0))


@road_kind("pothole")
def _pothole(f: MappingFields, base_dirs: list[Path]) -> Road:
    road = PotholeRoad(depth_m=f.number("depth_m", 0.05, positive=True), length_m=f.number("length_m", 0.6, positive=True),
                       edge_length_m=f.number("edge_length_m", 0.1, positive=True),
                       speed_m_s=f.number("speed_m_s", 10.0, positive=True),
                       start_time_s=f.number("start_time_s", 1.0, minimum=0.0))
    if 2.0 * road.edge_length_m > road.length_m:
        raise ConfigError(f.source, f"{f.prefix}.edge_length_m",
                          f"two edges ({2 * road.edge_length_m} m) are longer than the pothole ({road.length_m} m)")
    return road


@road_kind("sine")
def _sine(f: MappingFields, base_dirs: list[Path]) -> Road:
    return SineRoad(amplitude_m=f.number("amplitude_m", 0.01), frequency_hz=f.number("frequency_hz", 1.5, positive=True),
                    start_time_s=f.number("start_time_s", 1.0, minimum=0.0), fade_in_s=f.number("fade_in_s", 0.0, minimum=0.0))


@road_kind("chirp")
def _chirp(f: MappingFields, base_dirs: list[Path]) -> Road:
    return ChirpRoad(amplitude_m=f.number("amplitude_m", 0.01),
                     start_frequency_hz=f.number("start_frequency_hz", 0.5, positive=True),
                     end_frequency_hz=f.number("end_frequency_hz", 20.0, positive=True),
                     sweep_duration_s=f.number("sweep_duration_s", 20.0, positive=True),
                     start_time_s=f.number("start_time_s", 1.0, minimum=0.0), fade_in_s=f.number("fade_in_s", 0.0, minimum=0.0),
                     sweep=f.choice("sweep", ("linear", "logarithmic"), "linear"))


@road_kind("iso8608")
def _iso8608(f: MappingFields, base_dirs: list[Path]) -> Road:
    road_class = f.choice("road_class", tuple(ISO8608_GD_N0_M3), REQUIRED)
    n_min = f.number("n_min_cycles_m", 0.011, positive=True)
    n_max = f.number("n_max_cycles_m", 2.83, positive=True)
    spacing = f.number("spacing_m", 0.01, positive=True)
    if n_max <= n_min:
        raise ConfigError(f.source, f"{f.prefix}.n_max_cycles_m", f"must be > n_min_cycles_m ({n_min}), got {n_max}")
    if n_max > 0.5 / spacing:
        raise ConfigError(f.source, f"{f.prefix}.spacing_m",
                          f"grid too coarse for n_max_cycles_m = {n_max} (spacing must be <= {0.5 / n_max:g} m)")
    return Iso8608Road(road_class=road_class, speed_m_s=f.number("speed_m_s", 20.0, positive=True),
                       seed=f.integer("seed", 1, minimum=0), length_m=f.number("length_m", 1000.0, positive=True),
                       spacing_m=spacing, n_min_cycles_m=n_min, n_max_cycles_m=n_max,
                       waviness=f.number("waviness", 2.0, positive=True),
                       start_time_s=f.number("start_time_s", 0.0, minimum=0.0), fade_in_s=f.number("fade_in_s", 1.0, minimum=0.0))


@road_kind("csv")
def _csv(f: MappingFields, base_dirs: list[Path]) -> Road:
    field = f"{f.prefix}.file"
    path = resolve_path(f.string("file"), base_dirs, source=f.source, field=field)
    speed = f.number("speed_m_s", None, positive=True) if f.data.get("speed_m_s") is not None else None
    f.used.add("speed_m_s")
    return CsvRoad(path, speed_m_s=speed, start_time_s=f.number("start_time_s", 0.0, minimum=0.0),
                   height_offset_m=f.number("height_offset_m", 0.0))


@road_kind("sum")
def _sum(f: MappingFields, base_dirs: list[Path]) -> Road:
    roads = f.nonempty_list("roads")
    return SumRoad([road_from_mapping(road, f.source, base_dirs, prefix=f"{f.prefix}.roads[{i}]")
                    for i, road in enumerate(roads)])


def road_from_mapping(data: Any, source: str | Path = "<mapping>", base_dirs: list[Path] | None = None,
                      prefix: str = "scenario.road") -> Road:
    """Build a road from its mapping (the ``road:`` block of a scenario file).

    Parameters
    ----------
    data : Mapping
        ``{"type": <a key of ROAD_KINDS>, ...}`` with the fields of that kind, or
        ``{"type": "sum", "roads": [<road mapping>, ...]}`` (each road validated as a
        standalone one, its fields named ``<prefix>.roads[i].<field>``).
    source : str or Path
        The file the mapping came from (named in errors).
    base_dirs : list of Path, optional
        Folders against which a relative CSV path is resolved, in order.
    prefix : str
        Field path of the mapping in its file (named in errors).

    Returns
    -------
    Road
        The road model (:mod:`quarter_car_sim.roads`).

    Raises
    ------
    ConfigError
        Unknown type, missing or invalid field, unknown field, unreadable CSV.
    """
    fields = MappingFields(data, source, prefix)
    kind = fields.choice("type", tuple(ROAD_KINDS))
    road = ROAD_KINDS[kind](fields, list(base_dirs or []))
    fields.finish()
    return road


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario.

    Attributes
    ----------
    name, description : str
        Label and free text.
    duration_s : float
        Simulated duration [s].
    road : Road
        Road profile in time.
    source : str
        File it was loaded from.
    payload : Payload or None
        Weight put on the chassis during the run (None: none); pass it to the backend as
        ``make_backend(..., payload=scenario.payload)``.
    """

    name: str
    description: str
    duration_s: float
    road: Road
    source: str
    payload: Payload | None = None


def scenario_header(data: Any, source: str | Path, default_name: str,
                    road_field: str) -> tuple[MappingFields, str, str, float, Any]:
    """What every scenario mapping has: name, description, duration, and its road section.

    Returns the fields (for the caller's own fields and ``finish()``), the name, the
    description, the duration [s] and the road section's raw mapping (``road_field``).

    Raises
    ------
    ConfigError
        A missing or invalid field (named in the message).
    """
    fields = MappingFields(data, source, "scenario")
    name = fields.string("name", default_name)
    description = fields._get("description", "")
    if not isinstance(description, str):
        raise ConfigError(source, "scenario.description", f"expected a string, got {description!r}")
    duration = fields.number("duration_s", positive=True, maximum=86400.0)
    fields.used.add(road_field)
    if road_field not in data:
        raise ConfigError(source, f"scenario.{road_field}", "required field is missing")
    return fields, name, description, duration, data[road_field]


def scenario_block(path: Path) -> Any:
    """The ``scenario:`` mapping of a scenario file (ConfigError if unreadable or without one)."""
    return load_yaml_block(path, "scenario")


def scenario_from_mapping(data: Any, source: str | Path = "<mapping>", base_dirs: list[Path] | None = None,
                          default_name: str = "scenario") -> Scenario:
    """Validate and build a :class:`Scenario` from the ``scenario:`` mapping.

    Raises
    ------
    ConfigError
        A missing or invalid field (named in the message).
    """
    fields, name, description, duration, road_data = scenario_header(data, source, default_name, "road")
    road = road_from_mapping(road_data, source, base_dirs, prefix="scenario.road")
    fields.used.add("payload")
    payload = payload_from_mapping(data["payload"], source) if data.get("payload") is not None else None
    fields.finish()
    return Scenario(name=name, description=description, duration_s=duration, road=road, source=str(source),
                    payload=payload)


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario file (see the module docstring).

    Raises
    ------
    ConfigError
        Unreadable file, malformed YAML, or an invalid field (named in the message).
    """
    path = Path(path)
    return scenario_from_mapping(scenario_block(path), path, [path.resolve().parent], default_name=path.stem)
