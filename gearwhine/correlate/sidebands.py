"""Planetary sideband families: which carrier orders survive at a fixed sensor, and their levels.

Theory (derived here; McFadden & Smith 1985, Inalpolat & Kahraman 2009)
------------------------------------------------------------------------
Ring fixed, carrier angle ``θ_c``, planet ``p`` at carrier angle ``ψ_p``. A housing sensor sees
planet ``p``'s ring mesh through a transfer that depends on where the planet is, a window
``w(θ_c + ψ_p)`` periodic in one carrier revolution, times the mesh excitation
``g(Z_r θ_c + 2π γ_p)`` periodic in one tooth, with ``γ_p`` the mesh phase of planet ``p``
(fraction of a mesh cycle). Expanding ``w = Σ_m W_m e^{imθ}`` and ``g = Σ_h G_h e^{ihθ}``, the
sum over planets has lines at carrier order ``q = h Z_r + m`` with complex amplitude

.. math:: S_{h,m} = W_m G_h \\sum_{p=0}^{N-1} e^{i (m ψ_p + 2π h γ_p)} .

For the ring mesh the tooth geometry forces ``γ_p = Z_r ψ_p / 2π`` (mod 1), so the factor is
``Σ_p e^{i q ψ_p}``: for *equally spaced* planets (``ψ_p = 2πp/N``) it is ``N`` when ``q`` is a
multiple of ``N`` and 0 otherwise — only carrier orders ``q = kN`` survive at a fixed sensor,
whatever the phasing. With in-phase planets (``Z_r / N`` integer, the seed set: 108/3) these are
``h Z_r + kN``: the mesh harmonic itself and sidebands at multiples of the planet-pass
frequency. With sequentially phased planets (``Z_r / N`` not an integer) the mesh harmonic
``h Z_r`` is itself suppressed unless ``h Z_r ≡ 0 (mod N)``, and the dominant lines are the
multiples of ``N`` nearest to it (McFadden & Smith's result). For the sun mesh,
``γ_p = −Z_s ψ_p / 2π`` (the sun–planet mesh advances by ``Z_r θ_c − Z_s ψ_p``) and the factor is
``Σ_p e^{i(m − h Z_s) ψ_p}``; with ``N | (Z_s + Z_r)`` (the equal-spacing assembly condition) it
selects the same lines. Unequal spacing (Inalpolat & Kahraman's general case) gives fractional
factors; :func:`sideband_theory` computes ``|Σ_p e^{i(m ψ_p + 2π h γ_p)}| / N`` for any planet
angles and mesh phases and labels each line ``"survives"`` (>= 0.9), ``"partial"`` or
``"cancels"`` (<= 0.1). The theory says which lines are present; their levels follow ``W_m``
(the sensor's window), which it does not give.

References
----------
McFadden P.D., Smith J.D., "An explanation for the asymmetry of the modulation sidebands about
the tooth meshing frequency in epicyclic gear vibration", Proc. IMechE C 199(1), 1985, 65-70,
doi:10.1243/PIME_PROC_1985_199_092_02.
Inalpolat M., Kahraman A., "A theoretical and experimental investigation of modulation
sidebands of planetary gear sets", J. Sound Vib. 323, 2009, 677-696,
doi:10.1016/j.jsv.2009.01.004.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gearwhine.correlate._spectral import readonly
from gearwhine.correlate.cuts import order_cuts
from gearwhine.correlate.kinematics import PlanetaryKinematics
from gearwhine.correlate.spectrum import SIGNIFICANCE_DB, line_significance
from gearwhine.errors import GearwhineInputError

__all__ = ["SidebandTheory", "SidebandFamily", "sideband_theory", "sideband_family"]

SURVIVES = 0.9
CANCELS = 0.1


@dataclass(frozen=True, slots=True, kw_only=True)
class SidebandTheory:
    """Which lines of the family around mesh harmonic ``h`` survive at a fixed sensor.

    Parameters
    ----------
    harmonic : int
    carrier_orders : ndarray of int, shape (n_lines,)
        ``h Z_r + m``.
    offsets : ndarray of int, shape (n_lines,)
        ``m`` (``-n_max .. n_max``).
    factor : ndarray, shape (n_lines,)
        ``|Σ_p e^{i(m ψ_p + 2π h γ_p)}| / N`` in [0, 1].
    labels : tuple of str
        ``"survives"``, ``"partial"`` or ``"cancels"``.
    """

    harmonic: int
    carrier_orders: NDArray[np.int64]
    offsets: NDArray[np.int64]
    factor: NDArray[np.float64]
    labels: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "carrier_orders", readonly(np.asarray(self.carrier_orders)))
        object.__setattr__(self, "offsets", readonly(np.asarray(self.offsets)))
        object.__setattr__(self, "factor", readonly(np.asarray(self.factor, float)))
        if len(self.labels) != self.factor.size:
            raise GearwhineInputError("SidebandTheory needs one label per line")


def sideband_theory(
    kinematics: PlanetaryKinematics, *, harmonic: int = 1, n_max: int = 6,
    mesh: str = "ring", mesh_phases: NDArray[np.float64] | None = None,
) -> SidebandTheory:
    """Survival factor of each carrier order ``h Z_r + m``, ``|m| <= n_max`` (module docstring).

    Parameters
    ----------
    kinematics : PlanetaryKinematics
        Tooth counts and planet angles.
    harmonic : int
        Mesh harmonic ``h >= 1``.
    n_max : int
        Largest offset, carrier orders.
    mesh : {"ring", "sun"}
        Which mesh's phasing (geometric phases ``Z_r ψ_p / 2π`` or ``−Z_s ψ_p / 2π``).
    mesh_phases : ndarray, shape (N,), optional
        Explicit mesh phases ``γ_p`` (fractions of a mesh cycle), e.g. from
        ``gearwhine.simulate.phasing``; overrides ``mesh``.
    """
    h = int(harmonic)
    if h < 1:
        raise GearwhineInputError(f"harmonic={harmonic!r} must be >= 1")
    if int(n_max) < 0:  # one message per value: "harmonic=1 must be >= 1" misled
        raise GearwhineInputError(f"n_max={n_max!r} must be >= 0")
    psi = np.radians(np.asarray(kinematics.planet_angles_deg, dtype=np.float64))
    if mesh_phases is not None:
        gam = np.asarray(mesh_phases, dtype=np.float64)
        if gam.shape != psi.shape:
            raise GearwhineInputError(
                f"mesh_phases has shape {gam.shape}, expected ({kinematics.n_planets},)"
            )
    elif mesh == "ring":
        gam = kinematics.z_ring * psi / (2 * np.pi)
    elif mesh == "sun":
        gam = -kinematics.z_sun * psi / (2 * np.pi)
    else:
        raise GearwhineInputError(f"mesh={mesh!r} is not 'ring' or 'sun'")
    m = np.arange(-int(n_max), int(n_max) + 1)
    phase = m[:, None] * psi[None, :] + 2 * np.pi * h * gam[None, :]
    fac = np.abs(np.exp(1j * phase).sum(axis=1)) / psi.size
    fac = np.where(fac < 1e-12, 0.0, np.minimum(fac, 1.0))
    labels = tuple("survives" if f >= SURVIVES else "cancels" if f <= CANCELS else "partial"
                   for f in fac)
    return SidebandTheory(harmonic=h, carrier_orders=h * kinematics.z_ring + m, offsets=m,
                          factor=fac, labels=labels)


@dataclass(frozen=True, slots=True, kw_only=True)
class SidebandFamily:
    """Levels of the family of carrier orders around one mesh harmonic versus speed.

    Parameters
    ----------
    theory : SidebandTheory
    orders : ndarray, shape (n_lines,)
        The lines in orders of the map's reference shaft.
    rpm : ndarray, shape (n_rows,)
        Reference speed, rpm.
    amplitude : ndarray, shape (n_rows, n_lines)
        Band rms of each line.
    energy_ratio : ndarray, shape (n_rows,)
        Sideband energy ratio ``Σ_{m≠0} A_m^2 / A_0^2``.
    asymmetry : ndarray, shape (n_rows,)
        ``(E_+ − E_−) / (E_+ + E_−)`` of the upper (``m > 0``) and lower sideband energies.
    reference : str
    snr_db : ndarray, shape (n_lines,), optional
        Each line's power over the noise in its band, dB, from the map averaged over its rows
        (:func:`gearwhine.correlate.spectrum.line_significance`; floor from the bins between
        carrier orders).
    significant : ndarray of bool, shape (n_lines,), optional
        ``snr_db >= SIGNIFICANCE_DB`` (6 dB).
    """

    theory: SidebandTheory
    orders: NDArray[np.float64]
    rpm: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    energy_ratio: NDArray[np.float64]
    asymmetry: NDArray[np.float64]
    reference: str
    snr_db: NDArray[np.float64] | None = None
    significant: NDArray[np.bool_] | None = None

    def __post_init__(self) -> None:
        for name in ("orders", "rpm", "amplitude", "energy_ratio", "asymmetry"):
            object.__setattr__(self, name, readonly(np.asarray(getattr(self, name), float)))
        if self.amplitude.shape != (self.rpm.size, self.orders.size):
            raise GearwhineInputError("SidebandFamily.amplitude must be (n_rows, n_lines)")
        if self.snr_db is not None:
            object.__setattr__(self, "snr_db", readonly(np.asarray(self.snr_db, float)))
            sig = (self.snr_db >= SIGNIFICANCE_DB) if self.significant is None \
                else np.asarray(self.significant, dtype=bool)
            object.__setattr__(self, "significant", readonly(sig))
            if self.snr_db.shape != self.orders.shape or sig.shape != self.orders.shape:
                raise GearwhineInputError("SidebandFamily.snr_db needs one value per line")

    @property
    def mesh_snr_db(self) -> float:
        """SNR of the mesh harmonic itself (offset 0), dB (nan when not computed)."""
        if self.snr_db is None:
            return float("nan")
        return float(self.snr_db[self.theory.offsets == 0][0])

    @property
    def mesh_significant(self) -> bool:
        """Whether the mesh harmonic (offset 0) stands above its local noise floor."""
        return bool(self.mesh_snr_db >= SIGNIFICANCE_DB)

    def column_labels(self) -> tuple[str, ...]:
        """One label per line: the carrier order (``"105"``)."""
        return tuple(f"{int(q)}" for q in self.theory.carrier_orders)

    def to_frame(self):
        """Wide table: ``rpm``, ``energy_ratio``, ``asymmetry`` then one column per carrier
        order (rms)."""
        import pandas as pd

        data = {"rpm": self.rpm, "energy_ratio": self.energy_ratio,
                "asymmetry": self.asymmetry}
        for j, lab in enumerate(self.column_labels()):
            data[lab] = self.amplitude[:, j]
        return pd.DataFrame(data)

    def lines_frame(self, reference_level: float = 1.0):
        """One row per line: carrier order, offset, order, theory factor, label, mean level,
        ``snr_db`` and ``significant`` (when computed)."""
        import pandas as pd

        ms = np.mean(self.amplitude**2, axis=0)
        data = {
            "carrier_order": self.theory.carrier_orders,
            "offset": self.theory.offsets,
            "order": self.orders,
            "theory_factor": self.theory.factor,
            "theory": list(self.theory.labels),
            "mean_level_db": 10 * np.log10(np.maximum(ms, 1e-300) / reference_level**2),
        }
        if self.snr_db is not None:
            data["snr_db"] = self.snr_db
            data["significant"] = self.significant
        return pd.DataFrame(data)


def sideband_family(
    order_map, kinematics: PlanetaryKinematics, *, reference: str = "carrier",
    harmonic: int = 1, n_max: int = 6, bandwidth_carrier_orders: float = 1.0,
    mesh: str = "ring", mesh_phases: NDArray[np.float64] | None = None,
) -> SidebandFamily:
    """Cut the family ``h Z_r + m`` (carrier orders, ``|m| <= n_max``) out of an order map.

    Parameters
    ----------
    order_map : OrderMap
        In orders of ``reference``; its resolution must separate carrier orders (the window's
        main lobe must fit into ``bandwidth_carrier_orders``).
    kinematics : PlanetaryKinematics
    reference : {"sun", "carrier", "mesh", "planet_pass"}
        The shaft whose rpm the map was computed with.
    harmonic, n_max, mesh, mesh_phases
        See :func:`sideband_theory`.
    bandwidth_carrier_orders : float
        Full band of each line, carrier orders (default 1: the line spacing, so the bands
        tile the family without overlap).

    Returns
    -------
    SidebandFamily
    """
    if getattr(order_map, "axis_kind", None) != "order":
        raise GearwhineInputError("sideband_family needs an OrderMap")
    theory = sideband_theory(kinematics, harmonic=harmonic, n_max=n_max, mesh=mesh,
                             mesh_phases=mesh_phases)
    scale = float(kinematics.convert_order(1.0, "carrier", reference))
    orders = theory.carrier_orders * scale
    bw = float(bandwidth_carrier_orders) * scale
    if not 0 < bandwidth_carrier_orders <= 1:
        raise GearwhineInputError(
            f"bandwidth_carrier_orders={bandwidth_carrier_orders!r} must be in (0, 1]"
        )
    if orders.max() > order_map.order[-1]:
        raise GearwhineInputError(
            f"order map ends at order {order_map.order[-1]:g}; the family reaches "
            f"{orders.max():g} ({reference} orders): raise max_order"
        )
    from gearwhine.correlate._spectral import main_lobe_half_width_bins

    lobe = 2 * main_lobe_half_width_bins(order_map.window) * order_map.order_resolution
    if lobe > bw * (1 + 1e-9):
        raise GearwhineInputError(
            f"order_resolution={order_map.order_resolution:g} too coarse: the window's main "
            f"lobe ({lobe:g} orders) exceeds the line band ({bw:g} {reference} orders); use "
            f"order_resolution <= {bw / (2 * main_lobe_half_width_bins(order_map.window)):g}"
        )
    cuts = order_cuts(order_map, orders, bandwidth=bw, bandwidth_unit="order")
    a2 = cuts.amplitude**2
    m = theory.offsets
    centre = a2[:, m == 0][:, 0]
    upper = a2[:, m > 0].sum(axis=1)
    lower = a2[:, m < 0].sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ser = (upper + lower) / centre
        asym = np.where(upper + lower > 0, (upper - lower) / (upper + lower), 0.0)
    snr = _family_snr(order_map, orders, theory, scale, bw, lobe, n_max)
    return SidebandFamily(theory=theory, orders=orders, rpm=cuts.rpm, amplitude=cuts.amplitude,
                          energy_ratio=ser, asymmetry=asym, reference=reference, snr_db=snr)


def _family_snr(order_map, orders, theory, scale, bw, lobe, n_max) -> NDArray[np.float64] | None:
    """SNR of each line of the family on the row-averaged map. The floor comes from the bins
    at least a main lobe from every integer carrier order (where lines of a planetary set
    can sit), within n_max + 4 carrier orders of the line."""
    if order_map.rpm.size == 0:
        return None
    res = order_map.order_resolution
    dens = order_map.density.mean(axis=0)
    fw = (int(n_max) + 4) * scale
    q0 = int(np.floor((orders.min() - fw) / scale)) - 1
    q1 = int(np.ceil((orders.max() + fw) / scale)) + 1
    integer_q = np.arange(q0, q1 + 1) * scale
    n_avg = max(int(order_map.n_frames or order_map.rpm.size), 1)
    try:
        sig = line_significance(order_map.order, dens, orders, half_width=bw / 2,
                                n_averages=n_avg, floor_half_width=fw, exclude=integer_q,
                                exclude_half_width=max(lobe / 2 - res, 0.0))
    except GearwhineInputError:
        return None
    return sig.snr_db
