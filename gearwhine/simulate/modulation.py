"""Planet-pass modulation of the housing acceleration (eq. 30–32).

A fixed accelerometer on the ring/housing sees each planet pass (Neufond et al. 2019,
DOI 10.1177/0954406219853313, following Inalpolat & Kahraman 2009, J Sound Vib 323:677,
DOI 10.1016/j.jsv.2009.01.004):

.. math::

    a(t) = \\sum_{n=1}^{N} A_n(t)\\, w\\!\\left(t - \\frac{\\theta_n}{\\omega_c}\\right) U_n(t),
    \\qquad w(t) = \\tfrac12 - \\tfrac12\\cos(N\\omega_c t),

where :math:`A_n` is the acceleration (mesh-periodic, from the spectral solver) of the housing
point in front of planet n, and :math:`U_n` the Heaviside gates of eq. 32, open for one
:math:`T_c/N` per carrier revolution. Here the window is generalised to a Hann window of width
``width * T_c / N`` centred on the instant planet n passes the sensor. Planet n sits at carrier
angle :math:`\\psi_n` (increasing in the direction of rotation, as in
:mod:`gearwhine.simulate.phasing`), i.e. at :math:`\\omega_c t + \\psi_n` in the fixed frame, so
it faces a sensor at :math:`\\theta_s` at

.. math::

    t_n = \\frac{\\theta_s - \\psi_n}{\\omega_c} \\pmod{T_c},

the window's maximum (planet right under the sensor), with the gate open exactly over the
window's support. ``width`` must lie in (0, N] (at most one carrier revolution). The paper's
eq. 30 literally, :math:`w(t - \\theta_n/\\omega_c)` with :math:`w = \\tfrac12 - \\tfrac12
\\cos(N\\omega_c t)`, has its *zero* at :math:`\\theta_n/\\omega_c`: centring shifts every window
by the same :math:`T_c/(2N)`, which changes line phases only (not which carrier orders survive).

``width = 1`` (default) is eq. 31–32 literally: for equally spaced planets the windows sum to
:math:`\\tfrac12 - \\tfrac12\\cos(N\\omega_c t)`, so even perfectly identical planets give each
mesh harmonic at half amplitude (−6 dB) with ±N carrier-order sidebands at a quarter
(−6 dB relative to the halved line) — the paper's "few sidebands for perfect gears".
``width = 2`` gives half-overlapping windows summing to exactly 1 (no modulation for identical
planets).

Because the windows are :math:`T_c`-periodic and :math:`A_n` is :math:`T_c/Z_r`-periodic, the
modulated signal is periodic over one carrier revolution: its spectrum is a line spectrum at
carrier orders o (frequencies :math:`o f_c`),

.. math::

    X_o = \\sum_n \\sum_p \\hat A_n(p)\\, c_n(o - p Z_r),

with the window's exact Fourier coefficients :math:`c_n(k)`. :func:`modulated_spectrum` uses
this closed form (no leakage, vectorised over speeds); :func:`modulated_signal` evaluates eq. 30
in the time domain, and the DFT of that signal over an integer number of carrier revolutions
equals the closed form (tested).

For identical, equally spaced planets (mesh delays of :func:`gearwhine.simulate.phasing.
planet_phases`: ring :math:`-Z_r\\psi_n/2\\pi`, sun :math:`+Z_s\\psi_n/2\\pi`) the planet-sum
factor of line o is :math:`\\sum_n e^{io\\psi_n}`: only carrier orders that are multiples of N
survive (McFadden & Smith 1985, Proc IMechE C 199:287, DOI 10.1243/PIME_PROC_1985_199_092_02;
:func:`gearwhine.correlate.sidebands.sideband_theory`): the mesh harmonic m (order
:math:`mZ_r`) itself survives only if :math:`mZ_r \\equiv 0 \\pmod N`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine._arrays import readonly_copy as _ro
from gearwhine.errors import GearwhineInputError

__all__ = [
    "ModulatedSpectrum",
    "window_coefficients",
    "pass_times_s",
    "modulated_spectrum",
    "modulated_signal",
    "window_signals",
    "lines_to_grid",
]


def _check_geometry(n_planets, planet_angles_rad, width):
    n = int(n_planets)
    ang = np.asarray(planet_angles_rad, float).reshape(-1)
    if n < 1 or ang.size != n:
        raise GearwhineInputError(
            f"planet_angles_rad has {ang.size} entries for n_planets={n_planets}")
    if not 0 < float(width) <= n:
        raise GearwhineInputError(f"{width=} must be in (0, n_planets={n}]")
    return n, ang


def pass_times_s(
    planet_angles_rad: ArrayLike, carrier_frequency_hz: float, *, n_planets: int | None = None,
    sensor_angle_rad: float = 0.0,
) -> NDArray[np.float64]:
    """Instants :math:`t_n` in [0, T_c) at which planet n faces the sensor (s).

    Planet n is at :math:`\\omega_c t + \\psi_n` in the fixed frame (:math:`\\psi_n` increasing in
    the direction of rotation, :mod:`gearwhine.simulate.phasing`), so it passes a sensor at
    :math:`\\theta_s` at :math:`t_n = (\\theta_s - \\psi_n)/\\omega_c` (mod :math:`T_c`): the centre
    (maximum) of its window. ``n_planets`` is accepted for symmetry with the other functions.
    """
    ang = np.asarray(planet_angles_rad, float).reshape(-1)
    if n_planets is not None and int(n_planets) != ang.size:
        raise GearwhineInputError(
            f"planet_angles_rad has {ang.size} entries for n_planets={n_planets}")
    tc = 1.0 / float(carrier_frequency_hz)
    frac = (float(sensor_angle_rad) - ang) / (2 * np.pi)
    return np.mod(frac, 1.0) * tc


def window_coefficients(
    orders: ArrayLike,
    planet_angles_rad: ArrayLike,
    *,
    n_planets: int | None = None,
    width: float = 1.0,
    sensor_angle_rad: float = 0.0,
) -> NDArray[np.complex128]:
    """Fourier coefficients of each planet's gated Hann window over one carrier revolution.

    Parameters
    ----------
    orders : array_like of int, shape (n_orders,)
        Carrier orders k (cycles per carrier revolution).
    planet_angles_rad : array_like, shape (N,)
        Planet angles :math:`\\psi_n` in the carrier (rad), increasing in the direction of
        rotation (:mod:`gearwhine.simulate.phasing`).
    n_planets : int, optional
        N (default ``len(planet_angles_rad)``); sets the nominal window length T_c/N.
    width : float
        Window length in units of T_c/N (1 = eq. 31–32).
    sensor_angle_rad : float
        Angular position of the accelerometer.

    Returns
    -------
    ndarray, shape (N, n_orders), complex
        :math:`c_n(k) = \\frac1{T_c}\\int_0^{T_c} w_n(t)U_n(t) e^{-ik\\omega_c t}dt
        = \\beta[\\tfrac12\\,\\mathrm{sinc}(k\\beta) + \\tfrac14\\,\\mathrm{sinc}(k\\beta-1)
        + \\tfrac14\\,\\mathrm{sinc}(k\\beta+1)]\\, e^{-2\\pi i k t_n/T_c}`, with
        :math:`\\beta = ` width / N and normalised sinc.
    """
    ang = np.asarray(planet_angles_rad, float).reshape(-1)
    n, ang = _check_geometry(ang.size if n_planets is None else n_planets, ang, width)
    k = np.asarray(orders, float)
    beta = float(width) / n
    kb = k * beta
    mag = beta * (0.5 * np.sinc(kb) + 0.25 * np.sinc(kb - 1) + 0.25 * np.sinc(kb + 1))
    tn_frac = pass_times_s(ang, 1.0, n_planets=n, sensor_angle_rad=sensor_angle_rad)
    return mag[None, :] * np.exp(-2j * np.pi * np.outer(tn_frac, k))


@dataclass(frozen=True, slots=True, kw_only=True)
class ModulatedSpectrum:
    """Line spectrum of the modulated housing acceleration (eq. 30), per speed.

    Attributes
    ----------
    carrier_order : ndarray of int, shape (n_lines,)
        Carrier orders o >= 0 of the lines.
    carrier_frequency_hz : ndarray, shape (n_speeds,)
    coefficients : ndarray, shape (n_speeds, n_lines), complex
        Two-sided Fourier coefficients :math:`X_o` (units of the input, e.g. m/s^2).
    """

    carrier_order: NDArray[np.int64]
    carrier_frequency_hz: NDArray[np.float64]
    coefficients: NDArray[np.complex128]

    def __post_init__(self) -> None:
        for name in ("carrier_order", "carrier_frequency_hz", "coefficients"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        if self.coefficients.shape != (self.carrier_frequency_hz.size, self.carrier_order.size):
            raise GearwhineInputError("coefficients must be (n_speeds, n_lines)")

    @property
    def freq_hz(self) -> NDArray[np.float64]:
        """Line frequencies (Hz), shape (n_speeds, n_lines)."""
        return self.carrier_frequency_hz[:, None] * self.carrier_order[None, :]

    @property
    def rms(self) -> NDArray[np.float64]:
        """RMS of each line (the DC line's value itself), shape (n_speeds, n_lines)."""
        out = np.sqrt(2.0) * np.abs(self.coefficients)
        out[:, self.carrier_order == 0] = np.abs(self.coefficients[:, self.carrier_order == 0])
        return out


def modulated_spectrum(
    planet_harmonics: ArrayLike,
    mesh_carrier_order: int,
    planet_angles_rad: ArrayLike,
    carrier_frequency_hz: ArrayLike,
    *,
    width: float = 1.0,
    sensor_angle_rad: float = 0.0,
    n_sidebands: int | None = None,
) -> ModulatedSpectrum:
    """Closed-form carrier-order spectrum of eq. 30.

    Parameters
    ----------
    planet_harmonics : array_like, shape (n_speeds, N, P + 1) or (N, P + 1), complex
        Two-sided mesh-harmonic coefficients :math:`\\hat A_n(p)` of each planet's housing
        signal (e.g. acceleration in m/s^2; convention of
        :func:`gearwhine.simulate.spectral.harmonic_spectrum`).
    mesh_carrier_order : int
        Mesh frequency in carrier orders: :math:`Z_r` for a fixed ring.
    planet_angles_rad : array_like, shape (N,)
    carrier_frequency_hz : array_like, shape (n_speeds,) or scalar
    width, sensor_angle_rad
        See :func:`window_coefficients`.
    n_sidebands : int, optional
        Sidebands kept each side of every mesh harmonic (default ``4 * N``, capped at
        :math:`Z_r`). The window coefficients decay like :math:`k^{-3}`.

    Returns
    -------
    ModulatedSpectrum
        Lines at carrier orders 0 .. P Z_r + n_sidebands.
    """
    a = np.asarray(planet_harmonics, dtype=complex)
    squeeze = a.ndim == 2
    if squeeze:
        a = a[None]
    if a.ndim != 3:
        raise GearwhineInputError(f"planet_harmonics has shape {a.shape}, expected (S, N, P+1)")
    s, n, p1 = a.shape
    n, ang = _check_geometry(n, planet_angles_rad, width)
    zr = int(mesh_carrier_order)
    if zr < 1:
        raise GearwhineInputError(f"mesh_carrier_order={mesh_carrier_order} must be >= 1")
    fc = np.broadcast_to(np.asarray(carrier_frequency_hz, float), (s,)).copy()
    if np.any(fc < 0):
        raise GearwhineInputError("carrier_frequency_hz must be >= 0")
    nsb = min(4 * n, zr) if n_sidebands is None else int(n_sidebands)
    if nsb < 0:
        raise GearwhineInputError(f"{n_sidebands=} must be >= 0")
    pmax = p1 - 1
    offs = np.arange(-nsb, nsb + 1)
    c = window_coefficients(offs, ang, n_planets=n, width=width,
                            sensor_angle_rad=sensor_angle_rad)  # (N, n_off)
    n_lines = pmax * zr + nsb + 1
    out = np.zeros((s, n_lines), complex)
    # positive harmonics p >= 0: lines at p Zr + offs
    contrib = np.einsum("snp,nk->spk", a, c)  # (S, P+1, n_off)
    orders = np.arange(p1)[:, None] * zr + offs[None, :]
    keep = orders >= 0
    idx = np.broadcast_to(orders, contrib.shape[1:])[keep]
    np.add.at(out, (slice(None), idx), contrib[:, keep])
    # negative harmonics -p (coefficient conj(A_p)) land at -p Zr + offs: only p Zr <= nsb
    # reach non-negative orders
    for p in range(1, p1):
        if p * zr > nsb:
            break
        o = -p * zr + offs
        ok = o >= 0
        add = np.einsum("sn,nk->sk", np.conj(a[:, :, p]), c)[:, ok]
        np.add.at(out, (slice(None), o[ok]), add)
    return ModulatedSpectrum(carrier_order=np.arange(n_lines), carrier_frequency_hz=fc,
                             coefficients=out)


def modulated_signal(
    planet_harmonics: ArrayLike,
    mesh_phase_cycles: ArrayLike,
    carrier_angle_rad: ArrayLike,
    planet_angles_rad: ArrayLike,
    *,
    width: float = 1.0,
    sensor_angle_rad: float = 0.0,
) -> NDArray[np.float64]:
    """Eq. 30 in the time domain, for any (also non-stationary) speed history.

    Parameters
    ----------
    planet_harmonics : array_like, shape (N, P + 1) or (N, P + 1, n_t), complex
        Mesh-harmonic coefficients of each planet's housing signal; with a trailing time axis
        they may vary along the record (a run-up, interpolated between speeds).
    mesh_phase_cycles : array_like, shape (n_t,)
        Mesh phase in mesh cycles (f_mesh t at constant speed).
    carrier_angle_rad : array_like, shape (n_t,)
        Carrier angle (ω_c t at constant speed).
    planet_angles_rad : array_like, shape (N,)
    width, sensor_angle_rad
        See :func:`window_coefficients`.

    Returns
    -------
    ndarray, shape (n_t,)
        a(t) in the units of the harmonics.
    """
    a = np.asarray(planet_harmonics, complex)
    ph = np.asarray(mesh_phase_cycles, float)
    ca = np.asarray(carrier_angle_rad, float)
    if ph.shape != ca.shape or ph.ndim != 1:
        raise GearwhineInputError("mesh_phase_cycles and carrier_angle_rad must be equal 1-D")
    n, ang = _check_geometry(a.shape[0], planet_angles_rad, width)
    tau = float(width) / n  # window length in carrier revolutions
    centre = pass_times_s(ang, 1.0, n_planets=n, sensor_angle_rad=sensor_angle_rad)
    rev = ca / (2 * np.pi)  # carrier revolutions
    p = np.arange(a.shape[1])
    out = np.zeros(ph.size)
    chunk = 65536
    for i0 in range(0, ph.size, chunk):
        sl = slice(i0, i0 + chunk)
        e = np.exp(2j * np.pi * np.outer(p, np.mod(ph[sl], 1.0)))  # (P+1, n)
        for i in range(n):
            if a.ndim == 3:
                coef = a[i][:, sl]
                val = 2.0 * np.sum(coef * e, axis=0).real - coef[0].real
            else:
                val = 2.0 * (a[i] @ e).real - a[i, 0].real
            # signed distance (revolutions) to the nearest pass of planet i
            d = np.mod(rev[sl] - centre[i] + 0.5, 1.0) - 0.5
            gate = np.abs(d) < tau / 2  # Heaviside gates of eq. 32
            w = np.where(gate, 0.5 + 0.5 * np.cos(2 * np.pi * d / tau), 0.0)
            out[sl] += val * w
    return out


def window_signals(
    carrier_angle_rad: ArrayLike,
    planet_angles_rad: ArrayLike,
    *,
    width: float = 1.0,
    sensor_angle_rad: float = 0.0,
) -> NDArray[np.float64]:
    """The gated Hann windows :math:`w_n U_n` of eq. 31–32 along any carrier-angle history.

    For time-domain planet signals (e.g. a non-stationary run from
    :func:`gearwhine.simulate.timeint.integrate_newmark`), eq. 30 is
    ``(window_signals(...) * A).sum(axis=0)`` with ``A`` of shape (N, n_t).

    Parameters
    ----------
    carrier_angle_rad : array_like, shape (n_t,)
    planet_angles_rad : array_like, shape (N,)
    width, sensor_angle_rad
        See :func:`window_coefficients`.

    Returns
    -------
    ndarray, shape (N, n_t)
    """
    ang = np.asarray(planet_angles_rad, float).reshape(-1)
    n, ang = _check_geometry(ang.size, ang, width)
    tau = float(width) / n
    centre = pass_times_s(ang, 1.0, n_planets=n, sensor_angle_rad=sensor_angle_rad)
    rev = np.asarray(carrier_angle_rad, float) / (2 * np.pi)
    d = np.mod(rev[None, :] - centre[:, None] + 0.5, 1.0) - 0.5
    return np.where(np.abs(d) < tau / 2, 0.5 + 0.5 * np.cos(2 * np.pi * d / tau), 0.0)


def lines_to_grid(
    freq_hz: ArrayLike, rms: ArrayLike, freq_grid_hz: ArrayLike
) -> NDArray[np.float64]:
    """Put line spectra on a common frequency grid (power-summed per bin).

    Parameters
    ----------
    freq_hz, rms : array_like, shape (n_speeds, n_lines)
        Line frequencies (Hz) and rms amplitudes.
    freq_grid_hz : array_like, shape (n_freq,)
        Uniform bin centres starting at 0 (bin width = spacing).

    Returns
    -------
    ndarray, shape (n_speeds, n_freq)
        :math:`\\sqrt{\\sum \\mathrm{rms}^2}` of the lines falling in each bin; lines beyond
        the grid are dropped.
    """
    f = np.asarray(freq_hz, float)
    a = np.asarray(rms, float)
    grid = np.asarray(freq_grid_hz, float)
    if grid.ndim != 1 or grid.size < 2:
        raise GearwhineInputError("freq_grid_hz must be 1-D with >= 2 points")
    df = grid[1] - grid[0]
    if not df > 0 or not np.allclose(np.diff(grid), df, rtol=1e-9, atol=0):
        raise GearwhineInputError("freq_grid_hz must be uniform and increasing")
    idx = np.rint((f - grid[0]) / df).astype(np.int64)
    ok = (idx >= 0) & (idx < grid.size) & np.isfinite(a)
    s = f.shape[0]
    flat = (np.arange(s)[:, None] * grid.size + idx)[ok]
    power = np.bincount(flat, weights=(a**2)[ok], minlength=s * grid.size)
    return np.sqrt(power.reshape(s, grid.size))
