"""Mesh excitations of the planetary set: STE, mesh load, mesh stiffness, spectra (eq. 9-19).

:func:`compute_excitation` solves the multi-mesh contact (:mod:`gearwhine.simulate.contact`) at
``n_positions`` sun positions uniform over exactly one mesh period, at three torque levels
T (1 - h), T, T (1 + h) (h = ``torque_step``). The STE, load and load distribution are those at
T; the mesh stiffness (eq. 19) is the central finite difference in torque

    k_j(theta) = dF_j / d delta_j
               ~ (F_j(T(1+h)) - F_j(T(1-h))) / (delta_j(T(1+h)) - delta_j(T(1-h)))

per mesh and position: second-order accurate in h, and it captures the non-linearity of the
Hertzian contact (the compliances are linearised at each level's own load intensity) and changes
of the loaded zone with load (tooth modifications, errors). A mesh that carries no load at both
levels has k = 0. The tangent stiffness at a fixed loaded zone, 1^T H_S^-1 1, is kept as
``tangent_stiffness_n_per_m`` for comparison.

Mesh index j: 0..N-1 sun-planet n, N..2N-1 ring-planet n (n = 0 the reference planet).

The contact model is the set's ``[model] contact`` / ``body_coupling`` (default: extended
contact beyond the theoretical path, :mod:`gearwhine.simulate.flank`, and adjacent teeth
coupled through the body, :mod:`gearwhine.simulate.sector`); the structural compliance is
assembled once and shared by the three torque levels. Sampling: a fixed ``n_positions``, or
``"auto"``, which doubles it until the STE harmonics the response uses are converged (see
:func:`compute_excitation`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from gearwhine._arrays import readonly_copy as _ro
from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.contact import (
    ContactModel,
    ContactSolution,
    build_contact_model,
    mesh_nodes,
    solve_contact_levels,
    sun_mesh_total_force_n,
)
from gearwhine.simulate.gearset import GearSet, resolve_gearset

__all__ = ["Excitation", "Harmonics", "UnloadedPlanetWarning", "compute_excitation",
           "harmonics_of", "unloaded_planets"]


class UnloadedPlanetWarning(UserWarning):
    """A planet carries no load: its meshes are separated (pin error larger than the static
    mesh deflection, or a light torque). It is modelled without mesh springs.

    ``planet`` (1-based, as in the message) and ``clearance_m`` are attributes."""

    def __init__(self, message: str, planet: int = 0, clearance_m: float = float("nan")):
        super().__init__(message)
        self.planet = planet
        self.clearance_m = clearance_m


def unloaded_planets(force_n: NDArray[np.float64], gap_m: NDArray[np.float64],
                     total_approach_m: NDArray[np.float64], n_planets: int
                     ) -> list[tuple[int, float]]:
    """Planets whose two meshes carry no load at any sun position, with their clearance.

    Parameters
    ----------
    force_n : ndarray (n_pos, 2N)
        Mesh forces of the static solution (sun meshes first).
    gap_m : ndarray (n_pos, 2N, n_pairs, n_slices)
        Initial node gaps (profile modifications + errors), 0 outside the path.
    total_approach_m : ndarray (n_pos,)
        delta = delta_n + delta_{n+N} (eq. 11), common to every planet.
    n_planets : int

    Returns
    -------
    list of (planet index, clearance m)
        The clearance is the smallest, over the mesh period, of (smallest sun-side gap +
        smallest ring-side gap - total approach): how much more approach the planet's
        meshes would need to touch (> 0 for a separated planet).
    """
    out = []
    n = int(n_planets)
    for p in range(n):
        if np.any(force_n[:, p] > 0) or np.any(force_n[:, n + p] > 0):
            continue
        g_s = gap_m[:, p].reshape(gap_m.shape[0], -1).min(axis=1)
        g_r = gap_m[:, n + p].reshape(gap_m.shape[0], -1).min(axis=1)
        out.append((p, float(np.min(g_s + g_r - total_approach_m))))
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class Harmonics:
    """One-sided harmonics of per-mesh periodic signals over one mesh period.

    Attributes
    ----------
    order : ndarray (H,)
        Harmonic numbers 1..H of the mesh frequency.
    complex_amplitude : ndarray (2N, H), complex
        X_h such that x(phi) = mean + sum_h Re(X_h exp(2 pi i h phi)), phi in mesh periods.
    amplitude : ndarray (2N, H)
        |X_h| (same unit as the signal: m for STE, N/m for stiffness, N for load).
    phase_rad : ndarray (2N, H)
    mean : ndarray (2N,)
    quantity : str
    """

    order: NDArray[np.int64]
    complex_amplitude: NDArray[np.complex128]
    amplitude: NDArray[np.float64]
    phase_rad: NDArray[np.float64]
    mean: NDArray[np.float64]
    quantity: str

    def __post_init__(self) -> None:
        for name in ("order", "complex_amplitude", "amplitude", "phase_rad", "mean"):
            a = np.array(getattr(self, name))
            a.setflags(write=False)
            object.__setattr__(self, name, a)


def harmonics_of(x: NDArray, n_harmonics: int = 10, quantity: str = "") -> Harmonics:
    """Harmonics 1..H of signals ``x`` (2N, n_pos) sampled uniformly over one period."""
    x = np.asarray(x, dtype=float)
    n_pos = x.shape[-1]
    h = int(n_harmonics)
    if not 1 <= h <= n_pos // 2 - 1:
        raise GearwhineInputError(f"n_harmonics={n_harmonics!r} must be in [1, {n_pos // 2 - 1}]")
    spec = np.fft.rfft(x, axis=-1) / n_pos
    c = 2.0 * spec[..., 1:h + 1]
    return Harmonics(
        order=np.arange(1, h + 1), complex_amplitude=c, amplitude=np.abs(c),
        phase_rad=np.angle(c), mean=spec[..., 0].real, quantity=quantity,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Excitation:
    """Parametric excitations of the 2N meshes over one mesh period (SI).

    Attributes
    ----------
    ste_m : ndarray (2N, n_pos)
        Static transmission error of each mesh = its approach along the line of action (m).
    k_mesh_n_per_m : ndarray (2N, n_pos)
        Mesh stiffness k_j = dF_j / d delta_j (eq. 19), N/m.
    load_n : ndarray (2N, n_pos)
        Transmitted load F_j along the line of action, N.
    mean_stiffness_n_per_m : ndarray (2N,)
        Mean of ``k_mesh_n_per_m`` over the period.
    mesh_phase : ndarray (n_pos,)
        Sun positions as fractions of one mesh period, k / n_pos, in [0, 1).
    load_sharing : ndarray (N,)
        Share of the total sun-side load carried by each planet, mean over the period
        (sums to 1; 1/N for perfect equal sharing). The ISO load-sharing factor K_gamma is
        ``load_sharing_factor`` = N x the maximum share.
    torque_nm : float
        Output (carrier) torque, N m.
    n_planets : int
    total_force_n : float
        F_T, total load along the sun-planet lines of action (eq. 15), N.
    tangent_stiffness_n_per_m : ndarray (2N, n_pos)
        1^T H_S^-1 1 at the fixed loaded zone (N/m).
    load_distribution_n : ndarray (2N, n_pos, n_pairs, n_slices)
        Node loads along the contact lines, N (0 unloaded or outside the path).
    contact_roll_m : ndarray (2N, n_pos, n_pairs, n_slices)
        Planet roll length of each node's conjugate point (m): beyond the theoretical path
        for the extended-contact nodes, NaN for nodes that cannot carry load. The pair axis
        starts, per position and mesh, at the first pair that can touch.
    slice_z_m : ndarray (n_slices,)
        Slice centres across the face width (m, 0 = mid-face).
    torque_step : float
        Relative step of the central difference.
    gearset_name : str
    diagnostics : Mapping (read-only)
        ``converged`` (bool), ``n_iter`` (per torque level), ``max_complementarity_violation``,
        ``contact``, ``body_coupling``, ``extended_contact_m`` (per mesh type, the largest
        loaded distance beyond the theoretical path, m); with ``n_positions="auto"`` also
        ``sampling_change``, ``sampling_converged``, ``n_positions_checked``,
        ``n_harmonics_converged``, ``harmonic_tolerance``.
    """

    ste_m: NDArray[np.float64]
    k_mesh_n_per_m: NDArray[np.float64]
    load_n: NDArray[np.float64]
    mean_stiffness_n_per_m: NDArray[np.float64]
    mesh_phase: NDArray[np.float64]
    load_sharing: NDArray[np.float64]
    torque_nm: float
    n_planets: int
    total_force_n: float = float("nan")
    tangent_stiffness_n_per_m: NDArray[np.float64] | None = None
    load_distribution_n: NDArray[np.float64] | None = None
    contact_roll_m: NDArray[np.float64] | None = None
    slice_z_m: NDArray[np.float64] | None = None
    torque_step: float = float("nan")
    gearset_name: str = ""
    diagnostics: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = int(self.n_planets)
        if n < 1:
            raise GearwhineInputError(f"Excitation: n_planets={self.n_planets!r} must be >= 1")
        m = 2 * n
        for name in ("ste_m", "k_mesh_n_per_m", "load_n"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.ndim != 2 or a.shape[0] != m:
                raise GearwhineInputError(
                    f"Excitation: {name} has shape {a.shape}, expected ({m}, n_pos)"
                )
            if not np.all(np.isfinite(a)):
                raise GearwhineInputError(f"Excitation: {name} has non-finite values")
        n_pos = np.shape(self.ste_m)[1]
        for name in ("k_mesh_n_per_m", "load_n"):
            if np.shape(getattr(self, name))[1] != n_pos:
                raise GearwhineInputError(f"Excitation: {name} must have {n_pos} positions")
        if np.shape(self.mean_stiffness_n_per_m) != (m,):
            raise GearwhineInputError(f"Excitation: mean_stiffness_n_per_m must have shape ({m},)")
        ph = np.asarray(self.mesh_phase, dtype=float)
        if ph.shape != (n_pos,) or np.any(ph < 0) or np.any(ph >= 1):
            raise GearwhineInputError(
                f"Excitation: mesh_phase must be ({n_pos},) fractions in [0, 1)"
            )
        if np.shape(self.load_sharing) != (n,):
            raise GearwhineInputError(f"Excitation: load_sharing must have shape ({n},)")
        if not self.torque_nm > 0:
            raise GearwhineInputError(f"Excitation: torque_nm={self.torque_nm!r} must be > 0")
        object.__setattr__(self, "diagnostics", MappingProxyType(dict(self.diagnostics)))
        object.__setattr__(self, "n_planets", n)
        object.__setattr__(self, "torque_nm", float(self.torque_nm))
        for name in ("ste_m", "k_mesh_n_per_m", "load_n", "mean_stiffness_n_per_m", "mesh_phase",
                     "load_sharing", "tangent_stiffness_n_per_m", "load_distribution_n",
                     "contact_roll_m", "slice_z_m"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _ro(np.asarray(v, dtype=float)))

    @property
    def n_meshes(self) -> int:
        """2N."""
        return 2 * self.n_planets

    @property
    def n_positions(self) -> int:
        return self.ste_m.shape[1]

    @property
    def mean_ste_m(self) -> NDArray[np.float64]:
        """Mean STE per mesh (2N,), m."""
        return self.ste_m.mean(axis=1)

    @property
    def loaded_meshes(self) -> NDArray[np.bool_]:
        """(2N,) bool: meshes that carry load at some sun position. False is an unloaded
        planet's separated mesh: no contact, so its ``ste_m`` row is a placeholder the contact
        does not define, and the dynamics give it no spring."""
        return np.any(np.asarray(self.load_n) > 0, axis=1)

    @property
    def load_sharing_factor(self) -> float:
        """ISO 6336 K_gamma = N x max share (1 for perfect sharing)."""
        return float(self.n_planets * np.max(self.load_sharing))

    def harmonics(
        self, n_harmonics: int = 10,
        quantity: Literal["ste", "stiffness", "load"] = "ste",
    ) -> Harmonics:
        """Harmonics 1..``n_harmonics`` of the mesh frequency for each mesh.

        Parameters
        ----------
        n_harmonics : int
        quantity : {"ste", "stiffness", "load"}

        Returns
        -------
        Harmonics
        """
        x = {"ste": self.ste_m, "stiffness": self.k_mesh_n_per_m, "load": self.load_n}.get(quantity)
        if x is None:
            raise GearwhineInputError(f"{quantity=} must be 'ste', 'stiffness' or 'load'")
        return harmonics_of(x, n_harmonics, quantity)


def compute_excitation(
    gearset: GearSet | str,
    *,
    torque_nm: float | None = None,
    n_positions: int | Literal["auto"] | None = None,
    n_slices: int | None = None,
    torque_step: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    contact: Literal["extended", "theoretical"] | None = None,
    body_coupling: Literal["sector", "none"] | None = None,
    body_influence: Callable | None = None,
    n_harmonics_converged: int | None = None,
    harmonic_tolerance: float | None = None,
) -> Excitation:
    """STE, loads and mesh stiffness of all 2N meshes over one mesh period.

    Parameters
    ----------
    gearset : GearSet or str
        A gear set, a TOML path or a bundled name (``"neufond2019"``).
    torque_nm : float, optional
        Output (carrier) torque, N m (default: the set's ``output_torque_nm``).
    n_positions : int or "auto", optional
        Sun positions per mesh period (uniform, phase k / n_positions); default the set's
        ``[model] n_positions``. ``"auto"``: start at 256 and double (solving only the new,
        interleaved positions) until every STE harmonic 1..H (H = ``n_harmonics_converged``)
        changes by less than ``harmonic_tolerance`` relative between n and 2n positions, in
        every mesh; harmonics more than 60 dB below the mesh's strongest one are exempt
        (relative to that floor). The 2n solution is returned; ``diagnostics`` hold the
        criterion (``sampling_change``, ``sampling_converged``). At most 8192 positions.
    n_slices : int, optional
        Slices across the face width per contact line; default ``[model] n_slices`` (20).
    torque_step : float, optional
        Relative torque step h of the central difference (default ``gearset.model``).
    progress : callable (done, total), optional
    contact : {"extended", "theoretical"}, optional
        Contact search beyond the theoretical path (default ``[model] contact``).
    body_coupling : {"sector", "none"}, optional
        Sector-FE coupling of adjacent teeth (default ``[model] body_coupling``).
    body_influence : callable, optional
        ``SectorSpec -> SectorInfluence``, e.g. an on-disk cache at the edge
        (:func:`gearwhine.io.sector_cache.sector_influence_cached`).
    n_harmonics_converged, harmonic_tolerance : optional
        The ``"auto"`` criterion (defaults ``[model]``: 100 harmonics, 0.02).

    Returns
    -------
    Excitation

    Examples
    --------
    >>> exc = compute_excitation("neufond2019", torque_nm=100.0, n_positions=64, n_slices=8)
    >>> exc.ste_m.shape, round(float(exc.load_sharing.sum()), 12)
    ((6, 64), 1.0)
    """
    gs = resolve_gearset(gearset)
    torque = gs.output_torque_nm if torque_nm is None else float(torque_nm)
    if not (np.isfinite(torque) and torque > 0):
        raise GearwhineInputError(f"torque_nm={torque_nm!r} must be > 0")
    n_positions = gs.model.n_positions if n_positions is None else n_positions
    n_slices = gs.model.n_slices if n_slices is None else n_slices
    auto = isinstance(n_positions, str) and n_positions == "auto"
    if not auto and (isinstance(n_positions, bool | str) or int(n_positions) != n_positions
                     or n_positions < 8):
        raise GearwhineInputError(f"n_positions={n_positions!r} must be an integer >= 8 or "
                                  "'auto'")
    if isinstance(n_slices, bool) or int(n_slices) != n_slices or not 1 <= n_slices <= 400:
        raise GearwhineInputError(f"n_slices={n_slices!r} must be an integer in [1, 400]")
    step = gs.model.torque_step if torque_step is None else float(torque_step)
    if not 0.0 < step < 0.5:
        raise GearwhineInputError(f"torque_step={torque_step!r} must be in (0, 0.5)")
    h_req = gs.model.n_harmonics_converged if n_harmonics_converged is None \
        else int(n_harmonics_converged)
    tol = gs.model.harmonic_tolerance if harmonic_tolerance is None else float(harmonic_tolerance)
    if not 1 <= h_req <= 2000:
        raise GearwhineInputError(f"n_harmonics_converged={n_harmonics_converged!r} must be in "
                                  "[1, 2000]")
    if not 0.0 < tol < 0.5:
        raise GearwhineInputError(f"harmonic_tolerance={harmonic_tolerance!r} must be in "
                                  "(0, 0.5)")
    model = build_contact_model(gs, n_slices=int(n_slices), contact=contact,
                                body_coupling=body_coupling, body_influence=body_influence)
    geo = model.geometry
    n = gs.n_planets
    ft = sun_mesh_total_force_n(gs, geo, torque)
    eps = np.array([geo.sun_planet.contact_ratio, geo.planet_ring.contact_ratio])
    w_unit = 1.0 / (n * gs.face_width_m * eps)        # load intensity per N of F_T
    forces = [ft, ft * (1.0 - step), ft * (1.0 + step)]

    def solve(phase):
        roll, ip, gap = mesh_nodes(model, phase)
        sols = solve_contact_levels(model, roll, ip, gap, forces, [f * w_unit for f in forces])
        return {"roll": roll, "gap": gap, "ip": ip, "sols": sols}

    extra: dict = {}
    if not auto:
        n_pos = int(n_positions)
        if progress:
            progress(0, 1)
        res = solve(np.arange(n_pos) / n_pos)
        if progress:
            progress(1, 1)
    else:
        n_pos = max(256, 2 * (h_req + 2))
        n_pos = 1 << int(math.ceil(math.log2(n_pos)))
        res = solve(np.arange(n_pos) / n_pos)
        change = float("inf")
        done = 0
        while True:
            odd = solve((2 * np.arange(n_pos) + 1) / (2 * n_pos))
            res2 = _interleave(res, odd)
            a = res["sols"][0].approach_m.T
            b = res2["sols"][0].approach_m.T
            change = _harmonic_change(a, b, h_req)
            done += 1
            if progress:
                progress(done, done + 1)
            res, n_pos = res2, 2 * n_pos
            if change <= tol or n_pos >= 8192:
                break
        extra = {"sampling_change": change, "sampling_converged": bool(change <= tol),
                 "n_positions_checked": n_pos // 2, "n_harmonics_converged": h_req,
                 "harmonic_tolerance": tol}
        if change > tol:
            warnings.warn(f"STE harmonics 1..{h_req} not converged to {tol:g} at "
                          f"{n_pos} positions (change {change:.3g})", stacklevel=2)
    sol0, lo, hi = res["sols"]
    roll, gap = res["roll"], res["gap"]
    phase = np.arange(n_pos) / n_pos
    df = hi.mesh_force_n - lo.mesh_force_n
    dd = hi.approach_m - lo.approach_m
    loaded = (np.abs(df) > 1e-9 * ft)
    k = np.where(loaded, df / np.where(loaded, dd, 1.0), 0.0)        # (n_pos, 2N)
    # a mesh force within round-off of zero (the body-coupled block solve leaves ~1e-13 N on a
    # separated mesh) is zero: the same 1e-9 x total-force floor as the stiffness above
    force = np.where(np.abs(sol0.mesh_force_n) > 1e-9 * ft, sol0.mesh_force_n, 0.0)
    share = force[:, :n].mean(axis=0) / ft
    diags = {
        "converged": bool(sol0.converged and lo.converged and hi.converged),
        "n_iter": [sol0.n_iter, lo.n_iter, hi.n_iter],
        "max_complementarity_violation": max(sol0.max_complementarity_violation,
                                             lo.max_complementarity_violation,
                                             hi.max_complementarity_violation),
        "contact": model.contact,
        "body_coupling": "sector" if model.body is not None else "none",
        **extra,
    }
    if not diags["converged"]:
        raise RuntimeError(f"contact solver did not converge: {diags}")
    if model.contact == "extended":
        # a loaded node where the tip edge has no flank left to touch: the load is beyond
        # what the extension covers (very high load); say so instead of truncating silently
        edge = gap >= 0.999 * 10.0 * 30e-6
        for sol in (sol0, hi):
            if np.any((sol.load_n > 0) & edge):
                warnings.warn("extended contact reached the end of the flank at "
                              f"{torque:g} N m: loads there are truncated", stacklevel=2)
                break
    ext_len = _extended_length(model, roll, sol0.load_n)
    diags["extended_contact_m"] = ext_len
    # nodes that exist (in the path, or on the extended flank): padding nodes hold gap 0
    gap_nodes = np.where(res["ip"], gap, np.inf)
    for p, clear in unloaded_planets(force, gap_nodes, sol0.total_approach_m, n):
        angle = np.degrees(gs.planet_angles_rad[p]) if gs.planet_angles_rad else 360.0 * p / n
        warnings.warn(UnloadedPlanetWarning(
            f"{gs.name}: planet {p + 1} (at {angle:g} deg) carries no load at {torque:g} N m: "
            f"its meshes are separated by a clearance of {clear * 1e6:.3g} um (pin position "
            "error larger than the static mesh deflection); it is modelled without mesh "
            "springs and the other planets carry the load", p + 1, clear), stacklevel=2)
    return Excitation(
        ste_m=sol0.approach_m.T, k_mesh_n_per_m=k.T, load_n=force.T,
        mean_stiffness_n_per_m=k.mean(axis=0), mesh_phase=phase, load_sharing=share,
        torque_nm=torque, n_planets=n, total_force_n=ft,
        tangent_stiffness_n_per_m=sol0.tangent_stiffness_n_per_m.T,
        load_distribution_n=np.moveaxis(sol0.load_n, 0, 1),
        contact_roll_m=np.moveaxis(roll, 0, 1), slice_z_m=model.slice_z_m,
        torque_step=step, gearset_name=gs.name, diagnostics=diags,
    )


def _interleave(even: dict, odd: dict) -> dict:
    """Merge solutions at phases k/n and (2k+1)/2n into the 2n grid."""
    def mix(a, b):
        out = np.empty((a.shape[0] * 2,) + a.shape[1:], dtype=a.dtype)
        out[0::2], out[1::2] = a, b
        return out

    sols = []
    for a, b in zip(even["sols"], odd["sols"], strict=True):
        sols.append(ContactSolution(
            load_n=mix(a.load_n, b.load_n), approach_m=mix(a.approach_m, b.approach_m),
            mesh_force_n=mix(a.mesh_force_n, b.mesh_force_n),
            tangent_stiffness_n_per_m=mix(a.tangent_stiffness_n_per_m,
                                          b.tangent_stiffness_n_per_m),
            total_approach_m=mix(a.total_approach_m, b.total_approach_m),
            n_iter=max(a.n_iter, b.n_iter), converged=a.converged and b.converged,
            max_complementarity_violation=max(a.max_complementarity_violation,
                                              b.max_complementarity_violation)))
    return {"roll": mix(even["roll"], odd["roll"]), "gap": mix(even["gap"], odd["gap"]),
            "ip": mix(even["ip"], odd["ip"]),
            "sols": sols}


def _harmonic_change(coarse: NDArray, fine: NDArray, n_harmonics: int) -> float:
    """max over meshes and h <= H of |X_h(n) - X_h(2n)| / max(|X_h(2n)|, 1e-3 max_h |X_h|)."""
    h = min(n_harmonics, coarse.shape[-1] // 2 - 1)
    a = harmonics_of(coarse, h).complex_amplitude
    b = harmonics_of(fine, h).complex_amplitude
    floor = 1e-3 * np.max(np.abs(b), axis=1, keepdims=True)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), np.maximum(floor, 1e-30))))


def _extended_length(model: ContactModel, roll: NDArray, load: NDArray) -> list[float]:
    """Per mesh type, the largest distance beyond the theoretical path (either end) at which
    a node carries load (m; 0 with theoretical contact)."""
    out = []
    n = model.n_planets
    for m_idx, kind in enumerate(("sun_planet", "planet_ring")):
        mesh = model.geometry.mesh(kind)
        lo, hi = sorted((mesh.path_start_m, mesh.path_end_m))
        sl = slice(m_idx * n, (m_idx + 1) * n)
        r = roll[:, sl]
        on = (load[:, sl] > 0) & np.isfinite(r)
        if not np.any(on):
            out.append(0.0)
            continue
        rr = r[on]
        out.append(float(max(0.0, rr.max() - hi, lo - rr.min())))
    return out
