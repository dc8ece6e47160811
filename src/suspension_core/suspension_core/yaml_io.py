"""The project's one YAML loader: bounded, refusing what it cannot read safely.

Plain Python (PyYAML), no ROS.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any, Mapping

import yaml

from suspension_core.errors import ConfigError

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


def load_yaml_block(path: str | Path, key: str, *, alone: bool = False) -> Any:
    """The top-level ``key:`` block of a YAML file (:func:`load_yaml_file`), ConfigError if it has none.

    With ``alone``, any other top-level field is refused too (naming it).
    """
    data = load_yaml_file(path)
    if not isinstance(data, Mapping) or key not in data:
        raise ConfigError(path, key, f"missing top-level '{key}:' block")
    if alone:
        for other in data:
            if other != key:
                raise ConfigError(path, str(other), f"unknown top-level field (known: {key})")
    return data[key]
