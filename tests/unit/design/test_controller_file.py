"""The vertex-controller file: round trip, atomic write, and bad input named by file and field."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from suspension_control.design.controller_file import (ControllerFileError, StateSpaceMatrices,
                                                       load_vertex_controllers, save_vertex_controllers)

SHIPPED = Path(__file__).resolve().parents[3] / "config" / "controllers"


@pytest.fixture(scope="module")
def lpv():
    return load_vertex_controllers(SHIPPED / "lpv.yaml")


def test_shipped_files_load(lpv) -> None:
    assert lpv.parameter_names == ("rho1",) and lpv.bounds.tolist() == [[0.1, 0.9]]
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
    assert np.array_equal(lpv.blended([0.1]).A, lpv.vertices[0].discrete.A)
    mid = lpv.blended([0.5])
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
    lines[i] = lines[i].split("D:")[0] + "D: [[.nan]]"
    path.write_text("\n".join(lines))
    with pytest.raises(ControllerFileError, match="non-finite") as err:
        load_vertex_controllers(path)
    assert err.value.field == "vertices[0].continuous.D"


def test_unstable_vertex_is_rejected(lpv, tmp_path: Path) -> None:
    # A huge positive feedback of the deflection destabilizes the car; the hash still matches.
    bad = replace(lpv.vertices[0], continuous=replace(lpv.vertices[0].continuous, D=np.array([[5e6]])))
    from suspension_control.design.discretize import discretize
    bad = replace(bad, discrete=StateSpaceMatrices.from_state_space(
        discretize(bad.continuous.as_state_space(), lpv.sample_time_s, lpv.discretization)))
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
