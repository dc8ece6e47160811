"""The project's error for bad configuration: one type, naming the file, the field and the problem.

Every loader and validator of the stack (YAML files, vehicle, scenario, design, controller
files, node parameters) raises :class:`ConfigError` or a subclass of it; the executables
turn it into the one-line refusal and exit code 2 of :mod:`suspension_core.cli`.
"""
from __future__ import annotations

from pathlib import Path


class ConfigError(ValueError):
    """A configuration file or field is invalid; the message names the file and field."""

    def __init__(self, source: str | Path, field: str, problem: str) -> None:
        self.source = str(source)
        self.field = field
        self.problem = problem
        super().__init__(f"{source}: field '{field}': {problem}")
