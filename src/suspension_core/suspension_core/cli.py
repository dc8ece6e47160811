"""The command-line contract every executable of the project keeps.

Exit codes (the same for nodes and tools):

==========  ==============================================================================
``0``       done: the job finished and nothing was lost (a node stopped by Ctrl-C or
            SIGTERM also exits 0)
``1``       the job ran and failed: data lost, a peer lost, a write failed, a check failed
``2``       bad input, nothing done: an unreadable params file, an unknown parameter, a bad
            value, a missing input file, an output folder that cannot be written
``130``     a job that runs others (the demo) interrupted by Ctrl-C before it was done
==========  ==============================================================================

A refusal is one line on standard error, ``<program>: error: <what>: <problem>``, naming
the file, field or parameter; never a traceback. Inputs and output folders are checked
before any expensive work.

Plain Python, no ROS: the ROS side of the contract (``rclpy.init``, unknown parameters,
the node runner) is :mod:`suspension_ros.node_runner`.
"""
from __future__ import annotations

import os
import secrets
import stat
import sys
import tempfile
from pathlib import Path
from typing import Callable, Sequence

from suspension_core.errors import ConfigError
from suspension_core.yaml_io import load_yaml_file

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USAGE = 2



class UsageError(Exception):
    """Bad input (exit code 2); the message is one line naming what is wrong."""


def one_line(text: object) -> str:
    """``text`` squeezed onto one line (for messages that may carry newlines)."""
    return " ".join(str(text).split())


def print_error(program: str, message: object) -> None:
    """The one-line refusal or failure on standard error."""
    print(f"{program}: error: {one_line(message)}", file=sys.stderr, flush=True)


def params_files(args: Sequence[str] | None) -> list[str]:
    """The ``--params-file`` arguments of a ROS command line (``sys.argv`` when None)."""
    argv = list(sys.argv if args is None else args)
    return [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == "--params-file"]


def check_params_files(args: Sequence[str] | None) -> None:
    """Refuse a ``--params-file`` that is missing or not a YAML mapping, before rcl sees it.

    rcl's own refusal is a multi-line log and traceback; this one names the file and the
    problem on one line (:class:`UsageError`).
    """
    for name in params_files(args):
        try:
            data = load_yaml_file(Path(name))
        except ConfigError as exc:
            raise UsageError(f"params file {name}: {exc.problem}") from None
        if not isinstance(data, dict):
            raise UsageError(f"params file {name}: expected a mapping of node names to "
                             f"'ros__parameters', got {type(data).__name__}")
        for node_name, section in data.items():
            if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
                raise UsageError(f"params file {name}: field '{node_name}': expected a mapping with "
                                 f"'ros__parameters'")


def check_output_dir(path: str | Path, what: str = "output folder") -> Path:
    """Create ``path`` if needed and prove it writable (a file is created and removed).

    Raises :class:`UsageError` naming ``what`` and ``path``; call it before the expensive
    work, so that a read-only folder is found in a second, not after a long solve.
    """
    folder = Path(path)
    existing = next((p for p in (folder, *folder.parents) if os.path.lexists(p)), None)
    if existing is not None and not existing.is_dir():  # mkdir would only say "File exists"
        where = "is a file" if existing == folder else f"is under {existing}, a file"
        raise UsageError(f"{what} {folder}: {where}, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".write-check-"):
            pass
    except OSError as exc:
        raise UsageError(f"{what} {folder}: cannot write there: {exc.strerror or exc}") from None
    return folder


def check_output_file(path: str | Path, what: str = "output file") -> Path:
    """:func:`check_output_dir` of the file's folder; refuses a path that is a folder."""
    target = Path(path)
    if target.is_dir():
        raise UsageError(f"{what} {target}: is a folder")
    check_output_dir(target.parent if str(target.parent) else Path(os.curdir), what=f"{what} {target}: folder")
    return target


def check_input_file(path: str | Path, what: str = "input file", max_bytes: int | None = None) -> Path:
    """Refuse an input file that is missing, not a regular file, unreadable or too large.

    Raises :class:`UsageError` naming ``what`` and ``path``. A device or FIFO (``/dev/zero``)
    is refused before anything reads it; ``max_bytes`` bounds what a loader will read.
    """
    target = Path(path)
    try:
        info = target.stat()
    except OSError as exc:
        raise UsageError(f"{what} {target}: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise UsageError(f"{what} {target}: is a folder")
    if not stat.S_ISREG(info.st_mode):
        raise UsageError(f"{what} {target}: not a regular file")
    if max_bytes is not None and info.st_size > max_bytes:
        raise UsageError(f"{what} {target}: {info.st_size} bytes, more than the {max_bytes} accepted")
    try:
        with open(target, "rb"):
            pass
    except OSError as exc:
        raise UsageError(f"{what} {target}: cannot read: {exc.strerror or exc}") from None
    return target


def write_atomically(path: str | Path, write: Callable[[Path], None]) -> Path:
    """Write ``path`` through ``write(temporary)``, then rename the temporary over it.

    The temporary is in the same folder (so the rename is atomic) and removed if ``write``
    fails: a reader sees the old file or the new one, never half of one. It is created with
    the usual permissions (``0o666`` less the umask) and synced before the rename. An
    ``OSError`` (a full disk) names ``path``, not the temporary, in its ``filename``.
    """
    target = Path(path)
    temporary = target.with_name(f".{target.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        os.close(os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        try:
            write(temporary)
            with open(temporary, "rb") as handle:
                os.fsync(handle.fileno())
            os.replace(temporary, target)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise
    except OSError as exc:
        if exc.filename is None or exc.filename == str(temporary):
            exc.filename = str(target)
        raise
    return target


def write_text_atomically(path: str | Path, text: str) -> Path:
    """:func:`write_atomically` of a UTF-8 text."""
    return write_atomically(path, lambda temporary: temporary.write_text(text, encoding="utf-8"))
