"""Scenario files (``config/scenarios/*.yaml``): a road, a duration and optionally a payload.

Format::

    scenario:
      name: step_reference          # optional (default: file stem)
      description: "..."            # optional
      duration_s: 10.0              # simulated time; the plant stops there
      road:
        type: step                  # flat | step | bump | pothole | sine | chirp | iso8608 | csv | sum
        time_s: 5.0                 # fields of the road type (quarter_car_sim.roads)
        height_m: -0.04
      payload:                      # optional: weight put on the chassis (suspension_core.payload)
        mass_kg: 100.0
        start_time_s: 1.0
        ramp_time_s: 2.0            # half-cosine ramp; 0: ideal step

A relative ``road.file`` (CSV) is resolved against the scenario file's folder, then the
current directory, then ``$SUSPENSION_ROOT``. Errors name the file and the field.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from suspension_core.payload import Payload, payload_from_mapping
from quarter_car_sim.roads import Road, road_from_mapping
from suspension_core.fields import MappingFields
from suspension_core.errors import ConfigError
from suspension_core.yaml_io import load_yaml_file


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


def scenario_from_mapping(data: Any, source: str | Path = "<mapping>", base_dirs: list[Path] | None = None,
                          default_name: str = "scenario") -> Scenario:
    """Validate and build a :class:`Scenario` from the ``scenario:`` mapping."""
    fields = MappingFields(data, source, "scenario")
    name = fields.string("name", default_name)
    description = fields._get("description", "")
    if not isinstance(description, str):
        raise ConfigError(source, "scenario.description", f"expected a string, got {description!r}")
    duration = fields.number("duration_s", positive=True, maximum=86400.0)
    fields.used.add("road")
    if "road" not in data:
        raise ConfigError(source, "scenario.road", "required field is missing")
    road = road_from_mapping(data["road"], source, base_dirs, prefix="scenario.road")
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
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or "scenario" not in data:
        raise ConfigError(path, "scenario", "missing top-level 'scenario:' block")
    return scenario_from_mapping(data["scenario"], path, [path.resolve().parent], default_name=path.stem)
