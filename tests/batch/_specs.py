"""Sweep specs shared by the batch tests."""

from __future__ import annotations

from pathlib import Path

from gearwhine.simulate.gearset import bundled_gearset_path

SPEC = """
[sweep]
gearset = "coarse.toml"            # the seed set on a coarse contact grid (write_coarse_gearset)
speeds_rpm = "300:3000:300"        # 10 speeds: a lumped variant takes ~0.15 s
model = "lumped"
seed = 1
[vary]
"operating.output_torque_nm" = [80.0, 100.0]
# planet 1's pin error, um: 0 (equal sharing), 1 (K_gamma ~ 1.5), 2000 (a 2 mm "error", a
# unit slip the gear set refuses: a failing variant; an unloaded planet is no failure, see
# test_unloaded_planet_variant_is_a_row_with_a_note)
"errors.planet_position_error_um[1]" = [0.0, 1.0, 2000.0]
"""


def write_coarse_gearset(folder: Path) -> Path:
    """The bundled seed set with 64 positions per mesh period and 8 face slices (test speed)."""
    text = bundled_gearset_path("neufond2019").read_text(encoding="utf-8")
    for old, new in (("n_positions = 256", "n_positions = 64"), ("n_slices = 20", "n_slices = 8")):
        assert old in text
        text = text.replace(old, new)
    path = Path(folder) / "coarse.toml"
    path.write_text(text, encoding="utf-8")
    return path
