"""Radiated sound power of the housing (eq. 33–36).

.. math::

    W_{ac}(\\omega) = \\rho_0 c_0 S\\, \\sigma_{rad}(\\omega)\\, \\langle v^2(\\omega)\\rangle,
    \\qquad \\langle v^2\\rangle = \\frac1S\\int_S \\overline{v^2}\\,dS,
    \\qquad L_w = 10\\log_{10}(W_{ac}/W_{ref}),\\ W_{ref} = 10^{-12}\\,W

(Neufond et al. 2019, DOI 10.1177/0954406219853313, after Rigaud, Sabot & Perret-Liaudet 2000).
The surface integral is the area-weighted sum over radiating patches; the time mean square of a
harmonic of two-sided coefficient V is :math:`2|V|^2`.

Radiation factor. Above the plate critical frequency (eq. 36)

.. math:: f_c = \\frac{c_0^2}{2\\pi h}\\sqrt{\\frac{12\\rho(1-\\nu^2)}{E}}

the paper takes :math:`\\sigma = 1`. Below it this module offers (documented assumption, the
paper being silent since its harmonics lie above :math:`f_c`):

* ``"power"`` (default): :math:`\\sigma = (f/f_c)^p`, p = 2 by default — an engineering fit of
  the fall of the radiation efficiency of finite plates below coincidence (edge and corner
  modes; cf. Maidanik 1962, J Acoust Soc Am 34:809, whose curves fall by 10–20 dB an octave
  to two below :math:`f_c`);
* ``"unity"``: :math:`\\sigma = 1` at all frequencies (an upper bound).

Air: :math:`\\rho_0` = 1.2 kg/m³, :math:`c_0` = 343 m/s (20 °C, 1 atm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine._arrays import readonly_copy as _ro
from gearwhine.errors import GearwhineInputError

__all__ = [
    "RHO_AIR_KG_M3",
    "C_AIR_M_S",
    "W_REF_W",
    "SoundPower",
    "critical_frequency_hz",
    "radiation_factor",
    "sound_power",
    "sound_power_from_modes",
]

RHO_AIR_KG_M3 = 1.2
C_AIR_M_S = 343.0
W_REF_W = 1e-12

RadiationModel = Literal["power", "unity"]


def critical_frequency_hz(
    young_pa: float, poisson: float, density_kg_m3: float, thickness_m: float, *,
    c0_m_s: float = C_AIR_M_S,
) -> float:
    """Critical (coincidence) frequency of a plate of the housing's material (eq. 36), Hz.

    Examples
    --------
    A 10 mm steel plate:

    >>> round(critical_frequency_hz(210e9, 0.3, 7800.0, 0.010))
    1198
    """
    for name, v in (("young_pa", young_pa), ("density_kg_m3", density_kg_m3),
                    ("thickness_m", thickness_m), ("c0_m_s", c0_m_s)):
        if not float(v) > 0:
            raise GearwhineInputError(f"{name}={v} must be > 0")
    if not 0 <= float(poisson) < 0.5:
        raise GearwhineInputError(f"poisson={poisson} must be in [0, 0.5)")
    return float(c0_m_s**2 / (2 * np.pi * thickness_m)
                 * np.sqrt(12 * density_kg_m3 * (1 - poisson**2) / young_pa))


def radiation_factor(
    freq_hz: ArrayLike, critical_hz: float, *, model: RadiationModel = "power",
    exponent: float = 2.0,
) -> NDArray[np.float64]:
    """Radiation factor σ(f): 1 above the critical frequency (eq. 36), the model below.

    Parameters
    ----------
    freq_hz : array_like
    critical_hz : float
        :math:`f_c` (Hz), > 0.
    model : {"power", "unity"}
    exponent : float
        p of the ``"power"`` model.
    """
    f = np.asarray(freq_hz, float)
    if not float(critical_hz) > 0:
        raise GearwhineInputError(f"{critical_hz=} must be > 0")
    if model == "unity":
        return np.ones_like(f)
    if model != "power":
        raise GearwhineInputError(f"model={model!r} must be 'power' or 'unity'")
    if not exponent > 0:
        raise GearwhineInputError(f"{exponent=} must be > 0")
    x = np.clip(np.abs(f) / critical_hz, 0.0, None)
    return np.where(x >= 1.0, 1.0, x**exponent)


@dataclass(frozen=True, slots=True, kw_only=True)
class SoundPower:
    """Radiated sound power per speed and per harmonic (eq. 33–35).

    Attributes
    ----------
    freq_hz : ndarray, shape (n_speeds, n_harm)
        Harmonic frequencies (Hz).
    mean_square_velocity : ndarray, shape (n_speeds, n_harm)
        Area-weighted, time-averaged :math:`\\langle v^2\\rangle` per harmonic (m²/s²).
    radiation_factor : ndarray, shape (n_speeds, n_harm)
    power_w : ndarray, shape (n_speeds, n_harm)
        :math:`W_{ac}` per harmonic (W).
    lw_harmonic_db : ndarray, shape (n_speeds, n_harm)
        Per-harmonic level, dB re 1e-12 W (−inf where the power is 0).
    lw_db : ndarray, shape (n_speeds,)
        Total level (harmonics power-summed), dB re 1e-12 W.
    area_m2 : float
        Radiating area S.
    critical_frequency_hz : float
    """

    freq_hz: NDArray[np.float64]
    mean_square_velocity: NDArray[np.float64]
    radiation_factor: NDArray[np.float64]
    power_w: NDArray[np.float64]
    lw_harmonic_db: NDArray[np.float64]
    lw_db: NDArray[np.float64]
    area_m2: float
    critical_frequency_hz: float

    def __post_init__(self) -> None:
        for name in ("freq_hz", "mean_square_velocity", "radiation_factor", "power_w",
                     "lw_harmonic_db", "lw_db"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        if self.lw_db.shape != self.power_w.shape[:1]:
            raise GearwhineInputError("lw_db must be (n_speeds,)")


def sound_power(
    velocity_harmonics: ArrayLike,
    freq_hz: ArrayLike,
    area_m2: ArrayLike,
    critical_hz: float,
    *,
    model: RadiationModel = "power",
    exponent: float = 2.0,
    rho0_kg_m3: float = RHO_AIR_KG_M3,
    c0_m_s: float = C_AIR_M_S,
    include_static: bool = False,
) -> SoundPower:
    """Sound power radiated by the housing from its surface normal velocity (eq. 33–35).

    Parameters
    ----------
    velocity_harmonics : array_like, shape (n_speeds, n_surf, n_harm), complex
        Two-sided Fourier coefficients of the normal velocity at each radiating patch (m/s).
    freq_hz : array_like, shape (n_speeds, n_harm)
        Frequencies of the harmonics (Hz).
    area_m2 : array_like, shape (n_surf,)
        Patch areas (m²), > 0.
    critical_hz : float
        Critical frequency of eq. 36 (Hz).
    model, exponent
        Radiation factor below :math:`f_c`, see :func:`radiation_factor`.
    rho0_kg_m3, c0_m_s : float
        Air density and speed of sound.
    include_static : bool
        Whether harmonic 0 counts (a constant velocity radiates nothing; default False).

    Returns
    -------
    SoundPower
    """
    v = np.asarray(velocity_harmonics, complex)
    f = np.asarray(freq_hz, float)
    area = np.asarray(area_m2, float).reshape(-1)
    if v.ndim != 3:
        raise GearwhineInputError(f"velocity_harmonics has shape {v.shape}, expected (S, n_surf, "
                                  "n_harm)")
    if v.shape[1] != area.size:
        raise GearwhineInputError(f"area_m2 has {area.size} patches, velocities {v.shape[1]}")
    _check_area(area)
    s_tot = float(area.sum())
    ms = 2.0 * np.einsum("s,ksp->kp", area, np.abs(v) ** 2) / s_tot
    return _finish(ms, f, s_tot, critical_hz, model, exponent, rho0_kg_m3, c0_m_s,
                   include_static)


def _check_area(area):
    if area.size == 0 or np.any(~(area > 0)):
        raise GearwhineInputError("area_m2 must be non-empty and > 0")


def sound_power_from_modes(
    modal_velocity: ArrayLike,
    freq_hz: ArrayLike,
    surface_shapes: ArrayLike,
    area_m2: ArrayLike,
    critical_hz: float,
    *,
    model: RadiationModel = "power",
    exponent: float = 2.0,
    rho0_kg_m3: float = RHO_AIR_KG_M3,
    c0_m_s: float = C_AIR_M_S,
    include_static: bool = False,
) -> SoundPower:
    """:func:`sound_power` from modal velocities, without forming every patch's velocity.

    :math:`\\sum_s A_s |\\sum_k S_{sk} \\dot Q_k|^2 = \\dot Q^H (S^T \\mathrm{diag}(A) S)\\dot Q`:
    the surface enters through an ``n_modes x n_modes`` Gram matrix, so thousands of patches
    cost nothing per speed.

    Parameters
    ----------
    modal_velocity : array_like, shape (n_speeds, n_modes, n_harm), complex
        Two-sided coefficients of the modal velocities :math:`i\\omega Q_k` (m sqrt(kg)/s).
    freq_hz : array_like, shape (n_speeds, n_harm)
    surface_shapes : array_like, shape (n_surf, n_modes)
        Normal displacement of each patch per unit modal co-ordinate.
    area_m2 : array_like, shape (n_surf,)
    critical_hz, model, exponent, rho0_kg_m3, c0_m_s, include_static
        As :func:`sound_power`.
    """
    q = np.asarray(modal_velocity, complex)
    f = np.asarray(freq_hz, float)
    s = np.asarray(surface_shapes, float)
    area = np.asarray(area_m2, float).reshape(-1)
    if q.ndim != 3 or s.ndim != 2 or s.shape[1] != q.shape[1]:
        raise GearwhineInputError(
            f"modal_velocity {q.shape} and surface_shapes {s.shape} disagree on n_modes")
    if s.shape[0] != area.size:
        raise GearwhineInputError(f"area_m2 has {area.size} patches, surface_shapes {s.shape[0]}")
    _check_area(area)
    s_tot = float(area.sum())
    gram = (s.T * area) @ s  # (K, K)
    ms = 2.0 * np.einsum("skp,kl,slp->sp", q.conj(), gram, q, optimize=True).real / s_tot
    return _finish(ms, f, s_tot, critical_hz, model, exponent, rho0_kg_m3, c0_m_s,
                   include_static)


def _finish(ms, f, s_tot, critical_hz, model, exponent, rho0_kg_m3, c0_m_s, include_static):
    if f.shape != ms.shape:
        raise GearwhineInputError(f"freq_hz has shape {f.shape}, expected {ms.shape}")
    if not include_static:
        ms = np.where(f == 0, 0.0, ms)
    sigma = radiation_factor(f, critical_hz, model=model, exponent=exponent)
    w = rho0_kg_m3 * c0_m_s * s_tot * sigma * ms
    with np.errstate(divide="ignore"):
        lw_h = 10 * np.log10(w / W_REF_W)
        lw = 10 * np.log10(np.sum(w, axis=1) / W_REF_W)  # NaN stays NaN
    return SoundPower(freq_hz=f, mean_square_velocity=ms, radiation_factor=sigma, power_w=w,
                      lw_harmonic_db=lw_h, lw_db=lw, area_m2=s_tot,
                      critical_frequency_hz=float(critical_hz))
