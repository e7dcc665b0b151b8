"""An unloaded planet is physics, not a failure: the variant computes and its row says why."""

from __future__ import annotations

import numpy as np

from gearwhine.batch.spec import expand_variants, parse_sweep_spec
from gearwhine.batch.sweep import compute_variant, setup_sweep
from tests.batch._specs import SPEC, write_coarse_gearset


def test_unloaded_planet_variant_is_a_row_with_a_note(tmp_path) -> None:
    write_coarse_gearset(tmp_path)
    text = (SPEC.replace("[80.0, 100.0]", "[100.0]")
            .replace("[0.0, 1.0, 2000.0]", "[0.0, 30.0]"))
    spec = parse_sweep_spec(text, source="spec.toml", base_dir=tmp_path)
    setup = setup_sweep(spec)
    rows = {v.values["errors.planet_position_error_um[1]"]: compute_variant(setup, v)
            for v in expand_variants(spec)}
    ok, lagging = rows[0.0], rows[30.0]
    assert ok.status == "ok" and ok.metrics["n_unloaded_planets"] == 0
    assert "carry no load" not in ok.notes and "unloaded" not in ok.notes
    # 30 um of lag on planet 1 (the mesh deflection at 100 N m is ~1.5 um): planet 1 takes the
    # whole load, planets 0 and 2 separate; the row is computed, counts and names them
    assert lagging.status == "ok", lagging.error
    assert lagging.metrics["n_unloaded_planets"] == 2
    assert "planet 1 " in lagging.notes and "planet 3 " in lagging.notes
    # ISO K_gamma = N x the largest share: one planet carries everything
    assert abs(lagging.metrics["load_sharing_factor"] - 3.0) < 1e-6
    assert np.isfinite(lagging.dte_pp_um).any()
    # the STE metric is over loaded meshes only: planet 2 alone carries 3x the load, so its
    # STE fluctuation grows but stays of the order of the mesh deflection (a few um), not the
    # ~30 um "approach" of a separated mesh, which the chain does not use
    assert ok.metrics["ste_pp_max_um"] < lagging.metrics["ste_pp_max_um"] < 10.0
