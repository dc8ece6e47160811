"""suspension_core.skyhook: the parameter file refuses what the law cannot use, naming the field."""
import math

import pytest

from suspension_core.errors import ConfigError
from suspension_core.skyhook import load_skyhook_parameters, save_skyhook_parameters


def test_round_trip(tmp_path):
    path = tmp_path / "skyhook.yaml"
    save_skyhook_parameters(path, 0.75, 2500.0, {"grid": "test"})
    assert load_skyhook_parameters(path) == (0.75, 2500.0)


@pytest.mark.parametrize("alpha, c_sky, field", [
    (1.5, 2500.0, "skyhook.alpha"), (-0.1, 2500.0, "skyhook.alpha"), ("0.5", 2500.0, "skyhook.alpha"),
    (0.5, math.inf, "skyhook.c_sky_n_s_per_m"), (0.5, -1.0, "skyhook.c_sky_n_s_per_m"),
    (0.5, math.nan, "skyhook.c_sky_n_s_per_m"), (0.5, None, "skyhook.c_sky_n_s_per_m"),
])
def test_bad_values_are_refused_naming_the_field(tmp_path, alpha, c_sky, field):
    path = tmp_path / "skyhook.yaml"
    text = "skyhook:\n  alpha: {}\n  c_sky_n_s_per_m: {}\n".format(
        repr(alpha) if isinstance(alpha, str) else alpha,
        {math.inf: ".inf"}.get(c_sky, ".nan" if isinstance(c_sky, float) and math.isnan(c_sky) else
                               ("null" if c_sky is None else c_sky)))
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_skyhook_parameters(path)
    assert caught.value.field == field and str(path) in str(caught.value)
