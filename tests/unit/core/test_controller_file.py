"""The vertex-controller file: round trip, atomic write, and bad input named by file and field."""
from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from suspension_core.controller_file import (ControllerFileError, dump_vertex_controllers, load_vertex_controllers,
                                             save_vertex_controllers)
from suspension_core.state_space import StateSpace

SHIPPED = Path(__file__).resolve().parents[3] / "config" / "controllers"


@pytest.fixture(scope="module")
def lpv():
    return load_vertex_controllers(SHIPPED / "lpv.yaml")


def test_shipped_files_load(lpv) -> None:
    assert lpv.n_params == 1 and lpv.bounds.shape == (1, 2)  # rho1, or a parameter rho1 and rho2 are linear in
    assert len(lpv.vertices) == 2 and lpv.sample_time_s == 1e-3 and lpv.discretization == "tustin"
    for name in ("lti_comfort", "lti_roadholding", "example_lti"):
        lti = load_vertex_controllers(SHIPPED / f"{name}.yaml")
        assert lti.parameter_names == () and len(lti.vertices) == 1 and lti.gamma > 0


def test_round_trip_is_exact(lpv, tmp_path: Path) -> None:
    path = tmp_path / "k.yaml"
    save_vertex_controllers(lpv, path)
    again = load_vertex_controllers(path)
    for a, b in zip(lpv.vertices, again.vertices):
        for form in ("continuous", "discrete"):
            for m in "ABCD":
                assert np.array_equal(getattr(getattr(a, form), m), getattr(getattr(b, form), m))
    assert again.design_hash == lpv.design_hash and again.gamma == lpv.gamma
    assert [p.name for p in tmp_path.iterdir()] == ["k.yaml"]  # no temp file left behind


def test_blend_at_vertices_and_midpoint(lpv) -> None:
    low, high = lpv.bounds[0]
    assert np.array_equal(lpv.blended([low]).A, lpv.vertices[0].discrete.A)
    mid = lpv.blended([0.5 * (low + high)])
    assert np.allclose(mid.B, 0.5 * (lpv.vertices[0].discrete.B + lpv.vertices[1].discrete.B))


def _edit(tmp_path: Path, edit) -> Path:
    source = (SHIPPED / "lpv.yaml").read_text()
    doc = yaml.safe_load(source)
    edit(doc)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def _set(keys, value):
    def edit(doc):
        node = doc
        for k in keys[:-1]:
            node = node[k]
        node[keys[-1]] = value
    return edit


@pytest.mark.parametrize("edit, field", [
    (_set(["version"], 99), "version"),
    (_set(["sample_time_s"], -1.0), "sample_time_s"),
    (_set(["sample_time_s"], 2e-3), "vertices[0].discrete.A"),
    (_set(["discretization"], "euler"), "discretization"),
    (_set(["vertices", 1, "continuous", "B"], [[1.0]]), "vertices[1].continuous.B"),
    (_set(["vertices", 0, "discrete", "D"], [[".nan"]]), "vertices[0].discrete.D"),
    (_set(["vertices", 0, "coordinates"], [0.9]), "vertices[0].coordinates"),
    (_set(["metadata", "weights", "u_gain"], 1.0), "design_hash"),
    (lambda doc: doc["vertices"].pop(), "vertices"),
    (lambda doc: doc.pop("gamma"), "gamma"),
    (lambda doc: doc["metadata"].pop("vehicle"), "metadata.vehicle"),
])
def test_bad_file_names_the_field(tmp_path: Path, edit, field) -> None:
    path = _edit(tmp_path, edit)
    with pytest.raises(ControllerFileError) as err:
        load_vertex_controllers(path)
    assert err.value.field == field and err.value.path == str(path)
    assert str(path) in str(err.value) and field in str(err.value)


def test_nan_entry_is_rejected(tmp_path: Path) -> None:
    text = (SHIPPED / "lpv.yaml").read_text()
    path = tmp_path / "nan.yaml"
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.strip().startswith("D: [["))
    lines[i] = re.sub(r"D: \[\[[^,\]]+", "D: [[.nan", lines[i])  # the first entry, any number of inputs
    path.write_text("\n".join(lines))
    with pytest.raises(ControllerFileError, match="non-finite") as err:
        load_vertex_controllers(path)
    assert err.value.field == "vertices[0].continuous.D"


def test_unstable_vertex_is_rejected(lpv, tmp_path: Path) -> None:
    # A huge positive feedback of the deflection destabilizes the car; the hash still matches.
    column = lpv.inputs.index("deflection_m")
    direct = lpv.vertices[0].continuous.D.copy()
    direct[0, column] = 5e6
    bad = replace(lpv.vertices[0], continuous=replace(lpv.vertices[0].continuous, D=direct))
    from suspension_core.discretize import discretize
    bad = replace(bad, discrete=StateSpace.from_system(
        discretize(bad.continuous, lpv.sample_time_s, lpv.discretization)))
    broken = replace(lpv, vertices=(bad, lpv.vertices[1]))
    target = tmp_path / "k.yaml"
    target.write_text("previous content")
    with pytest.raises(ControllerFileError, match="unstable") as err:
        save_vertex_controllers(broken, target)
    assert err.value.field == "vertices[0].continuous"
    assert target.read_text() == "previous content"  # the failed write left the old file alone


def test_not_optimal_result_is_never_written(lpv, tmp_path: Path) -> None:
    target = tmp_path / "k.yaml"
    with pytest.raises(ControllerFileError, match="not 'optimal'"):
        save_vertex_controllers(replace(lpv, metadata={**lpv.metadata, "solver_status": "optimal_inaccurate"}), target)
    assert not target.exists()


def test_missing_and_malformed_files(tmp_path: Path) -> None:
    with pytest.raises(ControllerFileError) as err:
        load_vertex_controllers(tmp_path / "none.yaml")
    assert err.value.field == "<file>"
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: [1, 2")
    with pytest.raises(ControllerFileError) as err:
        load_vertex_controllers(bad)
    assert err.value.field == "<yaml>"


# --- format version 2: the controller inputs ------------------------------------------------------

BOTH = ("deflection_m", "sprung_accel_m_s2")


def deflection_controllers():
    """Two vertices over rho1: u_hinf = -(k_i + g_i / (s / w + 1)) z_def, one state (a stiffer car)."""
    from suspension_core.state_space import StateSpace
    w = 2 * np.pi * 5.0
    return [StateSpace(np.array([[-w]]), np.array([[w]]), np.array([[-g]]), np.array([[-k]]))
            for k, g in ((500.0, 5000.0), (1000.0, 1250.0))]


@pytest.fixture(scope="module")
def one_input(controller_set_factory):
    """A valid two-vertex LPV set with the one input z_def, built here (not a shipped file)."""
    return controller_set_factory(deflection_controllers())


@pytest.fixture(scope="module")
def two_input(controller_set_factory, acceleration_feedback):
    """The same vertices plus ``-c_sky v``, v the leaky integral of z_s'': inputs [z_def, z_s'']."""
    return controller_set_factory([acceleration_feedback(k, c_sky)
                                   for k, c_sky in zip(deflection_controllers(), (2000.0, 800.0))], BOTH)


def test_two_input_round_trip_is_exact(two_input, tmp_path: Path) -> None:
    path = tmp_path / "k.yaml"
    save_vertex_controllers(two_input, path)
    text = path.read_text()
    assert "\nversion: 2\n" in text and "\ninputs: [deflection_m, sprung_accel_m_s2]\n" in text
    again = load_vertex_controllers(path)
    assert again.inputs == BOTH and again.n_inputs == 2 and again.design_hash == two_input.design_hash
    for a, b in zip(two_input.vertices, again.vertices):
        for form in ("continuous", "discrete"):
            for m in "ABCD":
                assert np.array_equal(getattr(getattr(a, form), m), getattr(getattr(b, form), m))
    mid = again.blended([0.5])
    assert mid.B.shape == (again.n_states, 2) and mid.D.shape == (1, 2)
    assert np.allclose(mid.D, 0.5 * (again.vertices[0].discrete.D + again.vertices[1].discrete.D))


def test_design_hash_includes_the_inputs() -> None:
    import hashlib
    import json

    from suspension_core.controller_file import design_hash
    metadata = {"vehicle": {"sprung_mass_kg": 315.0}, "weights": {"u_gain": 0.05}, "unit_convention": "not hashed"}
    args = (metadata, 1e-3, "tustin", 1500.0)
    # The deflection alone hashes as version 1 did (no inputs entry), so a version-1 file keeps
    # its hash as version 2.
    version_1 = {"vehicle": {"sprung_mass_kg": 315.0}, "weights": {"u_gain": 0.05}, "scheduling": None,
                 "synthesis": None, "sample_time_s": 1e-3, "discretization": "tustin", "c0_n_s_per_m": 1500.0}
    text = json.dumps(version_1, sort_keys=True, separators=(",", ":"))
    assert design_hash(*args, ("deflection_m",)) == design_hash(*args) == \
        "sha256:" + hashlib.sha256(text.encode()).hexdigest()
    hashes = {design_hash(*args, inputs) for inputs in (("deflection_m",), BOTH, BOTH[::-1], ("sprung_accel_m_s2",))}
    assert len(hashes) == 4


def test_version_1_file_still_loads(one_input, tmp_path: Path) -> None:
    """A file without ``inputs`` at version 1: one input, z_def; written again, it becomes version 2."""
    doc = yaml.safe_load(dump_vertex_controllers(one_input))
    doc["version"] = 1
    del doc["inputs"]
    old = tmp_path / "v1.yaml"
    old.write_text(yaml.safe_dump(doc))
    loaded = load_vertex_controllers(old)
    assert loaded.inputs == ("deflection_m",) and loaded.design_hash == one_input.design_hash
    assert np.array_equal(loaded.vertices[1].discrete.B, one_input.vertices[1].discrete.B)
    save_vertex_controllers(loaded, tmp_path / "v2.yaml")
    again = yaml.safe_load((tmp_path / "v2.yaml").read_text())
    assert again["version"] == 2 and again["inputs"] == ["deflection_m"]
    doc["inputs"] = ["deflection_m"]  # not a version-1 field
    old.write_text(yaml.safe_dump(doc))
    with pytest.raises(ControllerFileError) as err:
        load_vertex_controllers(old)
    assert err.value.field == "inputs" and "version 1" in str(err.value)


@pytest.mark.parametrize("edit, field, words", [
    (_set(["inputs"], ["deflection_m", "sprung_velocity_m_s"]), "inputs[1]", "unknown input 'sprung_velocity_m_s'"),
    (_set(["inputs"], ["deflection_m", "deflection_m"]), "inputs[1]", "listed twice"),
    (_set(["inputs"], ["deflection_m", 3]), "inputs[1]", "expected an input name"),
    (_set(["inputs"], []), "inputs", "non-empty"),
    (_set(["inputs"], "deflection_m"), "inputs", "expected a list"),
    (lambda doc: doc.pop("inputs"), "inputs", "missing"),
    (_set(["inputs"], ["deflection_m"]), "vertices[0].continuous.B", "one column per input"),
    (_set(["vertices", 1, "discrete", "D"], [[0.0]]), "vertices[1].discrete.D", "expected shape (1, 2)"),
    (_set(["inputs"], list(BOTH[::-1])), "design_hash", "does not match"),
])
def test_bad_inputs_name_the_file_and_the_field(two_input, tmp_path: Path, edit, field, words) -> None:
    source = tmp_path / "source.yaml"
    save_vertex_controllers(two_input, source)
    doc = yaml.safe_load(source.read_text())
    edit(doc)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ControllerFileError) as err:
        load_vertex_controllers(path)
    message = str(err.value)
    assert err.value.field == field and err.value.path == str(path)
    assert str(path) in message and field in message and words in message and "\n" not in message


def test_bad_inputs_of_an_object_are_refused_on_save(two_input, tmp_path: Path) -> None:
    target = tmp_path / "k.yaml"
    with pytest.raises(ControllerFileError) as err:
        save_vertex_controllers(replace(two_input, inputs=("deflection_m", "tire_force_n")), target)
    assert err.value.field == "inputs[1]" and err.value.path == "<object>" and not target.exists()
