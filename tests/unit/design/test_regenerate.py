"""The shipped controller files are reproduced by their design files (within tolerance)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from suspension_control.cli.synthesize import main as synthesize_main
from suspension_control.design.criterion import controller_terms
from suspension_control.design.hinf_norm import frequency_response
from suspension_core.controller_file import load_vertex_controllers

REPO = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("name", ["lti_comfort", "lti_roadholding", "lpv",
                                  # Designed for a 20 Hz actuator; the semi-active LPV (W_u scheduled).
                                  "lti_comfort_20hz", "semi_lpv",
                                  # The full vehicle's corners, one design per axle.
                                  "full_vehicle/front_lti_comfort", "full_vehicle/rear_lti_comfort",
                                  "full_vehicle/front_lpv", "full_vehicle/rear_lpv"])
def test_shipped_file_is_regenerated(tmp_path: Path, name: str, capsys) -> None:
    out = tmp_path / f"{name.replace('/', '_')}.yaml"
    assert synthesize_main([str(REPO / "config" / "design" / f"{name}.yaml"), "--output", str(out)]) == 0
    assert "gamma =" in capsys.readouterr().out
    shipped = load_vertex_controllers(REPO / "config" / "controllers" / f"{name}.yaml")
    fresh = load_vertex_controllers(out)
    assert fresh.design_hash == shipped.design_hash
    assert fresh.gamma == pytest.approx(shipped.gamma, rel=1e-3)
    vehicle = shipped.vehicle()
    w = 2 * np.pi * np.logspace(-1, 2, 200)
    for a, b in zip(shipped.vertices, fresh.vertices):
        # Realizations may differ by a change of state basis: compare input-output behaviour.
        ga = frequency_response(a.continuous, w)
        gb = frequency_response(b.continuous, w)
        assert np.max(np.abs(ga - gb)) <= 1e-2 * np.max(np.abs(ga))
        ta = controller_terms(vehicle, a.continuous, shipped.c0_n_s_per_m, shipped.inputs)
        tb = controller_terms(vehicle, b.continuous, fresh.c0_n_s_per_m, fresh.inputs)
        assert tb == pytest.approx(ta, rel=1e-3)


def test_ill_posed_design_is_reported_in_words(tmp_path: Path, capsys) -> None:
    text = (REPO / "config" / "design" / "lti_comfort.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("zs_cutoff_hz: 6.0", "zs_cutoff_hz: -6.0").replace(
        "../vehicle/renault_scenic.yaml", str(REPO / "config" / "vehicle" / "renault_scenic.yaml")))
    out = tmp_path / "k.yaml"
    assert synthesize_main([str(bad), "--output", str(out)]) == 2
    err = capsys.readouterr().err
    assert "design.weights.zs_cutoff_hz" in err and "unstable" in err and str(bad) in err
    assert not out.exists()
    bad.write_text(text.replace("u_gain: 5.0e-2", "u_gain: 0.0").replace(
        "../vehicle/renault_scenic.yaml", str(REPO / "config" / "vehicle" / "renault_scenic.yaml")))
    assert synthesize_main([str(bad), "--output", str(out)]) == 2
    assert "D12 is rank deficient" in capsys.readouterr().err and not out.exists()
