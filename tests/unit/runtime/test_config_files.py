"""The project's one YAML loader (suspension_core.yaml_io.load_yaml_file): bounded, one-line refusals.

It reads every configuration file of the project, the controller's run-time files included.
"""
import os
import tracemalloc
from pathlib import Path

import pytest
import yaml

from suspension_core.errors import ConfigError
from suspension_core.yaml_io import MAX_YAML_ALIAS_NODES, MAX_YAML_FILE_BYTES, load_yaml_file

REPO = Path(__file__).resolve().parents[3]


def refusal(path) -> ConfigError:
    with pytest.raises(ConfigError) as err:
        load_yaml_file(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    return err.value


def test_every_shipped_yaml_file_loads_as_before() -> None:
    """The bounded (C) loader gives what yaml.safe_load gives, for every file in config/."""
    files = sorted(REPO.glob("config/**/*.yaml"))
    assert len(files) > 20
    biggest = max(f.stat().st_size for f in files)
    assert biggest * 10 < MAX_YAML_FILE_BYTES  # the limit is comfortably above the biggest shipped file
    for path in files:
        assert load_yaml_file(path) == yaml.safe_load(path.read_text()), path


def test_alias_bomb_is_refused_before_it_is_built(alias_bomb: Path) -> None:
    path = alias_bomb
    assert path.stat().st_size < 400
    tracemalloc.start()
    try:
        error = refusal(path)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert error.field == "<yaml>" and "MAX_YAML_ALIAS_NODES" in error.problem
    assert peak_bytes < 1 << 20  # 9**9 strings were never made


def test_a_few_aliases_and_merges_are_fine(tmp_path: Path) -> None:
    path = tmp_path / "merge.yaml"
    path.write_text("base: &base {k: 1.0, c: 2.0}\nfront:\n  <<: *base\n  c: 3.0\nrear: [*base, *base]\n")
    data = load_yaml_file(path)
    assert data["front"] == {"k": 1.0, "c": 3.0} and data["rear"] == [{"k": 1.0, "c": 2.0}] * 2
    # Up to the bound of added nodes, and not one more.
    items = MAX_YAML_ALIAS_NODES // 2 - 1
    path.write_text("a: &a [" + ",".join(["1"] * items) + "]\nb: *a\n")
    assert len(load_yaml_file(path)["b"]) == items
    path.write_text("a: &a [" + ",".join(["1"] * items) + "]\nb: *a\nc: *a\nd: *a\n")
    assert "MAX_YAML_ALIAS_NODES" in refusal(path).problem


def test_recursive_alias_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "loop.yaml"
    path.write_text("a: &a [1, *a]\n")
    assert "recursive" in refusal(path).problem


@pytest.mark.parametrize("kind, words", [("dev_zero", "character device"), ("fifo", "FIFO"), ("folder", "folder")])
def test_non_regular_files_are_refused_without_reading(tmp_path: Path, kind: str, words: str) -> None:
    if kind == "dev_zero":
        path = Path("/dev/zero")
    elif kind == "fifo":
        path = tmp_path / "fifo.yaml"
        os.mkfifo(path)  # no writer: a plain open() would wait for one forever
    else:
        path = tmp_path
    error = refusal(path)
    assert error.field == "<file>" and words in error.problem


def test_file_above_the_size_limit_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    comment = "# " + "x" * (MAX_YAML_FILE_BYTES - 20) + "\n"
    path.write_text(comment + "a: 1.0\n")  # just under: read
    assert path.stat().st_size <= MAX_YAML_FILE_BYTES and load_yaml_file(path) == {"a": 1.0}
    path.write_text(comment + "a: 1.0\n" + "b: 2.0\n" * 10)
    assert "MAX_YAML_FILE_BYTES" in refusal(path).problem


@pytest.mark.parametrize("body, words", [
    (b"a: [1, 2\nb: 3\n", "line 2"),
    (b"a: \xff\xfe\n", "UTF-8"),
    (b"[" * 5000 + b"]" * 5000, "malformed YAML"),   # nested too deeply
])
def test_malformed_files_name_the_problem(tmp_path: Path, body: bytes, words: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_bytes(body)
    assert words in str(refusal(path))


def test_missing_file_and_empty_file(tmp_path: Path) -> None:
    assert "cannot read" in refusal(tmp_path / "nowhere.yaml").problem
    (tmp_path / "empty.yaml").write_text("")
    assert load_yaml_file(tmp_path / "empty.yaml") is None
