"""The path policy: where a relative file name in a parameter or configuration file is looked for.

One policy for every file the stack reads: an absolute path as is; a relative one against
the folders the caller gives (the folder of the file that names it, first), then the
current folder, then the repository root (``$SUSPENSION_ROOT``, set by ``ros2_ws/env.sh``).
"""
from __future__ import annotations

import os
from pathlib import Path

from suspension_core.errors import ConfigError

#: The environment variable naming the repository root (``ros2_ws/env.sh`` sets it).
ROOT_VARIABLE = "SUSPENSION_ROOT"


def repository_root() -> Path:
    """The repository root: ``$SUSPENSION_ROOT`` when set, else the current folder.

    The base of the paths in the shipped parameter files (``config/...``); a file named
    relative to it resolves the same from any working folder once ``ros2_ws/env.sh`` is sourced.
    """
    return Path(os.environ.get(ROOT_VARIABLE) or os.getcwd())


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
    roots = [Path(d) for d in base_dirs] + [Path.cwd(), repository_root()]
    tried: list[str] = []
    for root in roots:
        if str(root) in tried:
            continue
        full = root / candidate
        if full.exists():
            return full.resolve()
        tried.append(str(root))
    raise ConfigError(source, field, f"file not found: {str(path)!r} (relative to {', '.join(tried)})")
