"""Unloaded planets: a pin position error larger than the static mesh deflection separates a
planet's meshes. That is an operating state, not an input error: no mesh spring for the
separated meshes, the other planets carry the load, a warning names the planet and its
clearance, and the chain (excitation -> modes -> spectral solver) runs on."""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest

from gearwhine.simulate.excitation import UnloadedPlanetWarning, compute_excitation
from gearwhine.simulate.gearset import bundled_gearset_path, gearset_from_dict


def _set(errors_um):
    with open(bundled_gearset_path("neufond2019"), "rb") as fh:
        d = copy.deepcopy(tomllib.load(fh))
    d["errors"]["planet_position_error_um"] = list(errors_um)
    return gearset_from_dict(d)


def _clearances(caught) -> dict[int, float]:
    out = {}
    for w in caught:
        assert f"planet {w.message.planet} " in str(w.message)
        assert f"clearance of {w.message.clearance_m * 1e6:.3g} um" in str(w.message)
        out[w.message.planet] = w.message.clearance_m
    return out


def _exc(errors_um, torque=100.0):
    with pytest.warns(UnloadedPlanetWarning) as caught:
        exc = compute_excitation(_set(errors_um), torque_nm=torque, n_positions=16, n_slices=6)
    return exc, _clearances(caught)


def test_pin_errors_unload_two_planets_with_named_clearances() -> None:
    exc, clear = _exc([8.0, -5.0, 0.0])
    assert set(clear) == {2, 3} and all(c > 0 for c in clear.values())
    n = exc.n_planets
    # planet 1 carries the whole load, the separated meshes none and have no spring
    np.testing.assert_allclose(exc.load_sharing, [1.0, 0.0, 0.0], atol=1e-12)
    sep = np.array([1, 2, n + 1, n + 2])
    assert np.all(exc.k_mesh_n_per_m[sep] == 0) and np.all(exc.load_n[sep] == 0)
    assert np.all(exc.mean_stiffness_n_per_m[[0, n]] > 0)
    # the clearance is linear in the pin error while planet 1 alone is loaded: 5 um more
    # error opens planet 2 by what 5 um opened it relative to planet 3 (the total approach
    # is unchanged, only the gap moves). The gaps are linear in the error: equal to rounding.
    _, clear2 = _exc([8.0, -10.0, 0.0])
    np.testing.assert_allclose(clear2[2] - clear[2], clear[2] - clear[3], rtol=1e-9)
    # and 5 um of tangential pin error opens BOTH meshes of the planet by 5 um along their
    # lines of action (projected by cos of each operating pressure angle, ~0.93-0.94 here);
    # the clearance sums the sun-side and ring-side gaps: 5 um x (cos a_s + cos a_r) = 9..10 um
    assert 9.0e-6 < clear[2] - clear[3] < 10.0e-6


def test_enough_torque_closes_the_meshes_again() -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", UnloadedPlanetWarning)  # no planet unloaded
        exc = compute_excitation(_set([1.0, -1.0, 0.0]), torque_nm=2000.0, n_positions=16,
                                 n_slices=6)
    assert np.all(exc.load_sharing > 0)


def test_the_chain_runs_on_with_an_unloaded_planet(tmp_path, capsys) -> None:
    from gearwhine.cli import main

    src = bundled_gearset_path("neufond2019").read_text()
    path = tmp_path / "unloaded.toml"
    path.write_text(src.replace("planet_position_error_um = [0.0, 0.0, 0.0]",
                                "planet_position_error_um = [8.0, -5.0, 0.0]"))
    code = main(["simulate", str(path), "--speeds-rpm", "1500", "--torque-nm", "100",
                 "--out", str(tmp_path / "sim.h5"), "--model", "lumped", "--positions", "16"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "planet 2 (at 120 deg) carries no load at 100 N m" in err
    assert "planet 3 (at 240 deg) carries no load" in err
    import h5py

    with h5py.File(tmp_path / "sim.h5", "r") as f:
        lw = np.asarray(f["lw_db"][()]) if "lw_db" in f else None
    if lw is not None:
        assert np.all(np.isfinite(lw))


def test_excitation_cli_names_separated_meshes_instead_of_an_ste(tmp_path, capsys) -> None:
    # a separated mesh has no contact anywhere: its "STE" would be the solver's placeholder
    # (tens of um of fluctuation from the clearance bookkeeping); the CLI must not print it as
    # an STE nor let it into the harmonic content, which comes from the loaded planet
    from gearwhine.cli import main

    text = bundled_gearset_path("neufond2019").read_text(encoding="utf-8")
    old = "planet_position_error_um = [0.0, 0.0, 0.0]"
    assert old in text
    gs = tmp_path / "lag.toml"
    gs.write_text(text.replace(old, "planet_position_error_um = [0.0, 30.0, 0.0]"))
    assert main(["excitation", str(gs), "--torque-nm", "100", "--positions", "32",
                 "--slices", "6", "--out", str(tmp_path / "e.h5"),
                 "--plot", str(tmp_path / "p")]) == 0
    cap = capsys.readouterr()
    warn = [ln for ln in cap.err.splitlines() if "carries no load" in ln]
    # one line each, no Python warning format (file:line: Category: ...)
    assert len(warn) == 2 and all(ln.startswith("gearwhine excitation: warning: ")
                                  for ln in warn), cap.err
    assert "UnloadedPlanetWarning" not in cap.err
    lines = cap.out.splitlines()
    for j in (0, 2, 3, 5):                     # planets 0 and 2 (0-based), both meshes
        row = next(ln for ln in lines if ln.strip().startswith(f"mesh {j} "))
        assert "separated" in row and "mean STE" not in row, row
    for j in (1, 4):
        row = next(ln for ln in lines if ln.strip().startswith(f"mesh {j} "))
        assert "mean STE" in row and "mean load 1051" in row, row   # F_T / 1 planet
    content = [ln for ln in lines if ln.strip().startswith(("sun-planet", "ring-planet"))]
    assert len(content) == 2 and all("(planet 1; planet 0 separated)" in ln for ln in content)
    assert (tmp_path / "p" / "ste.png").stat().st_size > 10_000
