"""Radiated sound power (eq. 33–36)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.acoustics import critical_frequency_hz, radiation_factor, sound_power


def test_critical_frequency_of_steel_plate() -> None:
    # textbook rule f_c * h ~ 12 Hz m for steel and aluminium in air (Cremer, Heckl & Petersson,
    # Structure-Borne Sound, 2005); the exact eq. 36 gives 11.9 Hz m for E=210 GPa, 7800 kg/m^3
    assert_allclose(critical_frequency_hz(210e9, 0.3, 7800.0, 0.01) * 0.01, 11.9, rtol=5e-3)
    # eq. 36 scales as 1/h
    assert_allclose(critical_frequency_hz(210e9, 0.3, 7800.0, 0.02),
                    0.5 * critical_frequency_hz(210e9, 0.3, 7800.0, 0.01), rtol=1e-12)


def test_piston_above_critical_frequency() -> None:
    # one patch of 1 m^2 vibrating at 1 mm/s rms above f_c: W = rho c S v_rms^2 (sigma = 1)
    v = np.array([[[0.0, 1e-3 / np.sqrt(2)]]], complex)  # two-sided coefficient: rms/sqrt(2)
    f = np.array([[0.0, 2000.0]])
    res = sound_power(v, f, [1.0], 1000.0)
    w = 1.2 * 343.0 * 1.0 * 1e-6
    assert_allclose(res.power_w[0, 1], w, rtol=1e-12)
    assert_allclose(res.lw_db[0], 10 * np.log10(w / 1e-12), rtol=1e-12)
    assert res.power_w[0, 0] == 0.0  # a constant velocity radiates nothing


def test_mean_square_velocity_is_area_weighted() -> None:
    v = np.zeros((1, 2, 2), complex)
    v[0, 0, 1] = 1.0
    v[0, 1, 1] = 3.0
    res = sound_power(v, np.array([[0.0, 5000.0]]), [3.0, 1.0], 1000.0)
    # <v^2> = (3 * 2|1|^2 + 1 * 2|3|^2) / 4 = 6
    assert_allclose(res.mean_square_velocity[0, 1], 6.0, rtol=1e-12)
    assert res.area_m2 == 4.0


def test_radiation_factor_is_one_above_fc_and_falls_below() -> None:
    f = np.array([100.0, 500.0, 999.0, 1000.0, 4000.0])
    s = radiation_factor(f, 1000.0)
    assert_allclose(s[3:], 1.0)
    assert np.all(np.diff(s) >= 0)
    assert_allclose(s[1], 0.25)  # default power law p = 2
    assert_allclose(radiation_factor(f, 1000.0, model="unity"), 1.0)


def test_bad_inputs() -> None:
    with pytest.raises(GearwhineInputError, match="thickness_m"):
        critical_frequency_hz(210e9, 0.3, 7800.0, 0.0)
    with pytest.raises(GearwhineInputError, match="area_m2"):
        sound_power(np.zeros((1, 2, 3)), np.zeros((1, 3)), [1.0], 1000.0)
    with pytest.raises(GearwhineInputError, match="model"):
        radiation_factor([1.0], 1000.0, model="maidanik")  # type: ignore[arg-type]


def test_modal_gram_route_equals_patch_velocities(rng) -> None:
    from gearwhine.simulate.acoustics import sound_power_from_modes

    nk, ns, nh = 5, 7, 4
    q = rng.normal(size=(2, nk, nh)) + 1j * rng.normal(size=(2, nk, nh))
    shapes = rng.normal(size=(ns, nk))
    area = rng.uniform(0.01, 0.1, ns)
    f = np.array([[0.0, 500.0, 1000.0, 1500.0], [0.0, 700.0, 1400.0, 2100.0]])
    a = sound_power(np.einsum("sk,bkp->bsp", shapes, q), f, area, 900.0)
    b = sound_power_from_modes(q, f, shapes, area, 900.0)
    # same sums in a different order: rounding only
    assert_allclose(b.power_w, a.power_w, rtol=1e-12)
    assert_allclose(b.lw_db, a.lw_db, rtol=1e-12)
