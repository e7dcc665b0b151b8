"""Speed run-up: the simulation chain swept over input speeds (composition only).

excitation (STE, mesh stiffness over one mesh period; H2) + modal basis (H3)
→ :func:`gearwhine.simulate.spectral.solve_parametric_sweep` (DTE, modal responses, stability)
→ observation responses, dynamic mesh forces
→ planet-pass modulation at a fixed accelerometer (:mod:`~gearwhine.simulate.modulation`)
→ radiated sound power (:mod:`~gearwhine.simulate.acoustics`).

Kinematics (ring fixed, sun input, carrier output): :math:`f_c = f_s Z_s/(Z_s+Z_r)`,
:math:`f_{mesh} = Z_r f_c`. The excitation is quasi-static (computed once at the operating
torque) and the modal basis speed-independent (the paper's assumptions).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine._arrays import readonly_copy as _ro
from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.acoustics import SoundPower, sound_power_from_modes
from gearwhine.simulate.modulation import ModulatedSpectrum, modulated_spectrum
from gearwhine.simulate.spectral import Method, Stability, solve_parametric_sweep

__all__ = [
    "BASIS_FACTOR",
    "basis_fmax_hz",
    "converged_sampling",
    "RunUp",
    "run_up",
    "parse_speeds_rpm",
    "carrier_frequency_hz",
    "mesh_frequency_hz",
    "planet_housing_acceleration",
    "housing_modulation",
    "housing_transfer",
    "transfer_inputs",
    "MODULATIONS",
    "auto_dte_basis",
    "radiated_power",
    "Whine",
    "simulate_whine",
    "SyntheticRun",
    "synthesize_run",
    "acoustic_setup",
    "residual_compliance_of",
    "static_mesh_compliance",
    "HousingRoundoffWarning",
    "ROUNDOFF_LEVEL",
    "housing_relative_level",
]

#: Housing motion below this fraction of the mesh deflections is rounding noise, not physics
#: (double precision: ~1e-16 relative; a real but stiff housing moves 1e-6 .. 1e-1 of them).
ROUNDOFF_LEVEL = 1e-9


class HousingRoundoffWarning(UserWarning):
    """The housing response (accelerometer, radiating surface) is at rounding level."""


def carrier_frequency_hz(speed_rpm: ArrayLike, zs: int, zr: int) -> NDArray[np.float64]:
    """Carrier frequency for a sun speed (rpm), ring fixed: :math:`f_s Z_s / (Z_s + Z_r)`."""
    return np.asarray(speed_rpm, float) / 60.0 * zs / (zs + zr)


def mesh_frequency_hz(speed_rpm: ArrayLike, zs: int, zr: int) -> NDArray[np.float64]:
    """Mesh frequency for a sun speed (rpm), ring fixed: :math:`Z_r f_c`."""
    return zr * carrier_frequency_hz(speed_rpm, zs, zr)


#: Most speeds one sweep may ask for (each is a spectral solve of the whole model).
MAX_SPEEDS = 100_000


#: Modal basis of the response chain: modes up to this multiple of the response band's top.
BASIS_FACTOR = 1.5


def basis_fmax_hz(fmax_hz: float, basis_fmax: float | None = None) -> float:
    """Cut-off of the modal basis for responses up to ``fmax_hz``: ``basis_fmax`` when given,
    else ``BASIS_FACTOR * fmax_hz``.

    Modes just above the response band still respond dynamically inside it (their resonance
    skirts); the static residual of the truncated modes is exact only far below them. Measured
    on the seed set (full model, 100 N m, 2000-3000 rpm, 2026-12-16): Lw with a 10 kHz basis
    is 1.6-4.2 dB below a 14 kHz one (its sun-side modes at 10.0, 11.4, 11.9 kHz enter only as
    static compliance), while 14 and 18 kHz agree within 0.3 dB; 1.5 f_max is the usual rule
    of modal truncation (e.g. 1.5-2 x the highest excitation frequency).

    Parameters
    ----------
    fmax_hz : float
        Top of the response band, Hz (> 0).
    basis_fmax : float, optional
        Explicit cut-off, Hz (>= fmax_hz).

    Returns
    -------
    float
        Hz.
    """
    if not (math.isfinite(fmax_hz) and fmax_hz > 0):
        raise GearwhineInputError(f"fmax_hz={fmax_hz!r} must be > 0")
    if basis_fmax is None:
        return BASIS_FACTOR * float(fmax_hz)
    if not (math.isfinite(basis_fmax) and basis_fmax >= fmax_hz):
        raise GearwhineInputError(f"basis cut-off {basis_fmax!r} Hz must be >= the response "
                                  f"band's top {fmax_hz:g} Hz")
    return float(basis_fmax)


def converged_sampling(gearset: Any, speeds_rpm: ArrayLike, fmax_hz: float,
                       n_harmonics: int | None = None) -> tuple[str, int, int]:
    """The excitation sampling and harmonic count every command uses by default.

    The response uses the mesh harmonics below ``fmax_hz`` at the lowest speed (at most 128):
    H = min(128, ceil(fmax_hz / f_mesh(min speed))), or ``n_harmonics`` when given. The sun
    positions are then chosen so that STE harmonics 1..H are converged (``n_positions="auto"``
    of :func:`~gearwhine.simulate.excitation.compute_excitation`: doubled until they change by
    less than the gear set's ``harmonic_tolerance`` between n and 2n, docs/excitation.md).

    Returns
    -------
    (n_positions, n_harmonics_converged, n_harmonics) : ("auto", int, int)
    """
    sp = np.asarray(speeds_rpm, dtype=np.float64)
    if sp.size == 0 or not np.all(np.isfinite(sp)) or not np.min(sp) > 0:
        raise GearwhineInputError("converged_sampling: speeds_rpm must be finite and > 0")
    if not (math.isfinite(fmax_hz) and fmax_hz > 0):
        raise GearwhineInputError(f"converged_sampling: {fmax_hz=} must be > 0")
    zs, zr = gearset.sun.teeth, gearset.ring.teeth
    f_low = float(mesh_frequency_hz(float(np.min(sp)), zs, zr))
    h = int(n_harmonics) if n_harmonics else int(min(128, max(1, math.ceil(fmax_hz / f_low))))
    return "auto", h, h


def parse_speeds_rpm(text: str) -> NDArray[np.float64]:
    """Parse ``"START:STOP:STEP"`` (inclusive of STOP when on the grid), ``"A,B,C"`` or ``"A"``.

    START > STOP is a run-down (``"3000:300:10"``: 3000, 2990, ..., 300); STEP is the
    spacing, > 0 (a negative STEP is accepted for a run-down).

    Examples
    --------
    >>> parse_speeds_rpm("100:300:100").tolist()
    [100.0, 200.0, 300.0]
    >>> parse_speeds_rpm("300:100:100").tolist()
    [300.0, 200.0, 100.0]
    """
    s = str(text).strip()
    try:
        if ":" in s:
            parts = [float(x) for x in s.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, st = parts
            if not all(np.isfinite(parts)):
                raise GearwhineInputError(
                    f"--speeds-rpm {text!r}: START, STOP and STEP must be finite numbers")
            if st < 0 and b < a:
                st = -st
            if not st > 0:
                raise GearwhineInputError(
                    f"--speeds-rpm {text!r}: STEP must be > 0 (START > STOP is a run-down)")
            count = np.floor(abs(b - a) / st + 1e-9) + 1
            if not count <= MAX_SPEEDS:  # checked before anything is allocated
                raise GearwhineInputError(
                    f"--speeds-rpm {text!r} asks for {count:.3g} speeds; the limit is "
                    f"{MAX_SPEEDS} (each speed is one spectral solve): use a coarser STEP"
                )
            n = int(count)
            out = a + (st if b >= a else -st) * np.arange(n)
        else:
            out = np.array([float(x) for x in s.split(",") if x.strip()])
            if out.size > MAX_SPEEDS:
                raise GearwhineInputError(f"--speeds-rpm lists {out.size} speeds; the limit is "
                                          f"{MAX_SPEEDS}")
    except GearwhineInputError:
        raise
    except ValueError:
        raise GearwhineInputError(
            f"--speeds-rpm {text!r} is not START:STOP:STEP or a comma list of rpm") from None
    if out.size == 0 or np.any(~np.isfinite(out)) or np.any(out < 0):
        raise GearwhineInputError(f"--speeds-rpm {text!r}: speeds must be finite and >= 0")
    return out


@dataclass(frozen=True, slots=True, kw_only=True)
class RunUp:
    """Stationary responses over a speed sweep.

    Attributes
    ----------
    speed_rpm, carrier_frequency_hz, mesh_frequency_hz : ndarray, shape (n_speeds,)
    harmonic : ndarray of int, shape (P + 1,)
        Mesh harmonic orders.
    phase : ndarray, shape (n_samples,)
        Mesh phases (cycles) of the time samples.
    dte : ndarray, shape (n_speeds, 2N, n_samples)
        Dynamic transmission errors over one mesh period (m); NaN where not converged.
    dte_harmonics : ndarray, shape (n_speeds, 2N, P + 1), complex
        Two-sided coefficients (m).
    mesh_force : ndarray, shape (n_speeds, 2N, n_samples)
        Total mesh force :math:`F_j(t) + k_j(t)(e_j(t) - \\delta_j(t))` (N), positive
        compressive: the contact force linearised about the quasi-static state, with
        :math:`F_j` the static load (``excitation.load_n``), :math:`\\delta_j` the loaded STE
        and :math:`e_j` the DTE, both compressions of the loaded flanks (the sign of
        :mod:`gearwhine.simulate.lumped`'s ``R_j^T x``). Eq. 25's stiffness term is
        :math:`k_j(e_j - \\delta_j)`; in the quasi-static limit :math:`e_j \\to \\delta_j`
        (with the whole static compliance in the basis, e.g. ``residual_compliance``) and the
        force is the static load.
    modal_harmonics : ndarray, shape (n_speeds, n_modes, P + 1), complex
    obs_names : tuple of str
    obs_displacement : ndarray, shape (n_speeds, n_obs, P + 1), complex
        Displacement harmonics at the observation points (m); see :meth:`response`.
    converged, stable : ndarray of bool, shape (n_speeds,)
    n_iter : ndarray of int, shape (n_speeds,)
    method : str
    excitation_harmonics : ndarray, shape (n_speeds, 2N, P + 1), complex
        Equivalent mesh excitation :math:`[K*\\Delta] - [G*E]` driving the modes (N), the
        input of the fixed-frame transfer (:mod:`~gearwhine.simulate.transfer`).
    """

    speed_rpm: NDArray[np.float64]
    carrier_frequency_hz: NDArray[np.float64]
    mesh_frequency_hz: NDArray[np.float64]
    harmonic: NDArray[np.int64]
    phase: NDArray[np.float64]
    dte: NDArray[np.float64]
    dte_harmonics: NDArray[np.complex128]
    mesh_force: NDArray[np.float64]
    modal_harmonics: NDArray[np.complex128]
    obs_names: tuple[str, ...]
    obs_displacement: NDArray[np.complex128]
    converged: NDArray[np.bool_]
    stable: NDArray[np.bool_]
    n_iter: NDArray[np.int64]
    method: str
    excitation_harmonics: NDArray[np.complex128] = field(
        default_factory=lambda: np.zeros((0, 0, 0), complex))

    def __post_init__(self) -> None:
        for name in ("speed_rpm", "carrier_frequency_hz", "mesh_frequency_hz", "harmonic",
                     "phase", "dte", "dte_harmonics", "mesh_force", "modal_harmonics",
                     "obs_displacement", "converged", "stable", "n_iter",
                     "excitation_harmonics"):
            object.__setattr__(self, name, _ro(getattr(self, name)))
        object.__setattr__(self, "obs_names", tuple(self.obs_names))
        if self.obs_displacement.shape[1] != len(self.obs_names):
            raise GearwhineInputError("obs_displacement and obs_names disagree")

    @property
    def freq_hz(self) -> NDArray[np.float64]:
        """Harmonic frequencies (Hz), shape (n_speeds, P + 1)."""
        return self.mesh_frequency_hz[:, None] * self.harmonic[None, :]

    @property
    def good(self) -> NDArray[np.bool_]:
        """Converged and stable speeds."""
        return self.converged & self.stable

    def response(
        self, shapes: ArrayLike | str,
        quantity: Literal["displacement", "velocity", "acceleration"] = "acceleration",
    ) -> NDArray[np.complex128]:
        """Harmonics of the response at observation DOFs.

        Parameters
        ----------
        shapes : str or array_like, shape (n_dof, n_modes)
            An observation name of the modal basis, or mode-shape rows of any DOFs
            (displacement per unit modal co-ordinate).
        quantity : {"displacement", "velocity", "acceleration"}
            Multiplies by 1, :math:`i\\omega`, :math:`-\\omega^2`.

        Returns
        -------
        ndarray, shape (n_speeds, n_dof, P + 1), complex (m, m/s or m/s^2)
        """
        if isinstance(shapes, str):
            if shapes not in self.obs_names:
                raise GearwhineInputError(
                    f"observation {shapes!r} not in the modal basis {list(self.obs_names)}")
            x = self.obs_displacement[:, [self.obs_names.index(shapes)]]
        else:
            s = np.atleast_2d(np.asarray(shapes, float))
            if s.shape[1] != self.modal_harmonics.shape[1]:
                raise GearwhineInputError(
                    f"shapes has {s.shape[1]} modes, the run-up {self.modal_harmonics.shape[1]}")
            x = np.einsum("dk,skp->sdp", s, self.modal_harmonics)
        w = 2j * np.pi * self.freq_hz[:, None, :]
        if quantity == "displacement":
            return x
        if quantity == "velocity":
            return w * x
        if quantity == "acceleration":
            return w**2 * x
        raise GearwhineInputError(f"quantity={quantity!r} must be displacement|velocity|"
                                  "acceleration")


def _attr(obj: Any, name: str, what: str):
    try:
        return getattr(obj, name)
    except AttributeError:
        raise GearwhineInputError(f"{what} has no {name!r}") from None


def run_up(
    gearset: Any,
    excitation: Any,
    modal: Any,
    speeds_rpm: ArrayLike,
    *,
    n_harmonics: int | None = None,
    method: Method = "gmres",
    stability: Stability = "hill",
    tol: float = 1e-6,
    max_iter: int = 200,
    residual_compliance: ArrayLike | Literal["auto"] | None = "auto",
    progress: Callable[[int, int], None] | None = None,
    dte_basis: Literal["model", "angle-averaged"] = "model",
) -> RunUp:
    """Sweep the stationary response over input speeds.

    Parameters
    ----------
    gearset : GearSet
        For the kinematics (``sun.teeth``, ``ring.teeth``).
    excitation : Excitation
        ``ste_m``, ``k_mesh_n_per_m`` and ``load_n``, (2N, n_positions), over one mesh period.
    modal : ModalBasis
        ``omega_rad_s``, ``zeta``, ``r`` (2N, n_modes), ``obs_names``, ``obs_shapes``.
    speeds_rpm : array_like, shape (n_speeds,)
        Input (sun) speeds, rpm, >= 0.
    n_harmonics, method, stability, tol, max_iter, residual_compliance
        Passed to :func:`~gearwhine.simulate.spectral.solve_parametric_sweep`
        (``residual_compliance``: static mesh compliance of the modes above the basis;
        ``"auto"`` takes it from the modal basis when it carries the full static mesh
        compliance, see :func:`residual_compliance_of`).
    progress : callable, optional
        ``progress(done, total)`` over the speeds.
    dte_basis : {"model", "angle-averaged"}
        ``"model"``: the DTE on the modal basis as it is (the housing frozen in the carrier
        frame). ``"angle-averaged"``: on the basis averaged over the N carrier positions
        that bring a planet where another was: the mesh-space transfer
        T_avg[i, j] = (1/N) sum_c T[s_c(i), s_c(j)] (planet indices shifted by c; realised as
        N copies of the modes with permuted, 1/sqrt(N) scaled mesh vectors, and the residual
        compliance averaged alike): identical planets then get identical DTE on a housing that
        is not axisymmetric (feet). The modal, observation and surface responses are those of
        the model's own modes to the
        resulting mesh excitation. Equal to ``"model"`` for an axisymmetric housing.

    Returns
    -------
    RunUp
        Speeds that did not converge (NaN responses) or are unstable are flagged in
        ``converged`` / ``stable``.
    """
    zs = int(_attr(_attr(gearset, "sun", "gear set"), "teeth", "sun"))
    zr = int(_attr(_attr(gearset, "ring", "gear set"), "teeth", "ring"))
    ste = np.asarray(_attr(excitation, "ste_m", "excitation"), float)
    kmesh = np.asarray(_attr(excitation, "k_mesh_n_per_m", "excitation"), float)
    load = np.asarray(_attr(excitation, "load_n", "excitation"), float)
    if load.shape != ste.shape or kmesh.shape != ste.shape:
        raise GearwhineInputError(
            f"excitation ste_m {ste.shape}, k_mesh_n_per_m {kmesh.shape} and load_n "
            f"{load.shape} must have the same shape (2N, n_positions)")
    omega = np.asarray(_attr(modal, "omega_rad_s", "modal basis"), float)
    zeta = np.asarray(_attr(modal, "zeta", "modal basis"), float)
    r = np.asarray(_attr(modal, "r", "modal basis"), float)
    if r.shape[0] != ste.shape[0]:
        raise GearwhineInputError(
            f"modal basis has {r.shape[0]} meshes, excitation {ste.shape[0]}")
    sp = np.atleast_1d(np.asarray(speeds_rpm, float))
    if sp.ndim != 1 or sp.size == 0 or np.any(~np.isfinite(sp)) or np.any(sp < 0):
        raise GearwhineInputError("speeds_rpm must be a non-empty 1-D array of finite rpm >= 0")
    fc = carrier_frequency_hz(sp, zs, zr)
    fm = zr * fc
    if isinstance(residual_compliance, str):
        if residual_compliance != "auto":
            raise GearwhineInputError(
                f"residual_compliance={residual_compliance!r} must be 'auto', None or a matrix")
        residual_compliance = residual_compliance_of(modal)
    if dte_basis not in ("model", "angle-averaged"):
        raise GearwhineInputError(f"dte_basis={dte_basis!r} must be 'model' or "
                                  "'angle-averaged'")
    if dte_basis == "angle-averaged":
        n = r.shape[0] // 2
        idx = np.arange(n)
        perms = [np.r_[(idx + c) % n, n + (idx + c) % n] for c in range(n)]
        r_dte = np.hstack([r[pm] for pm in perms]) / np.sqrt(n)
        om_dte, ze_dte = np.tile(omega, n), np.tile(zeta, n)
        res_dte = (None if residual_compliance is None else
                   sum(np.asarray(residual_compliance, float)[np.ix_(pm, pm)] for pm in perms)
                   / n)
    else:
        r_dte, om_dte, ze_dte, res_dte = r, omega, zeta, residual_compliance
    sw = solve_parametric_sweep(om_dte, ze_dte, r_dte, kmesh, ste, fm, tol=tol,
                                max_iter=max_iter, n_harmonics=n_harmonics, method=method,
                                stability=stability, residual_compliance=res_dte,
                                progress=progress)
    modal_harmonics = sw.modal_harmonics
    if dte_basis == "angle-averaged":
        # the model's own modes answer the (planet-symmetric) mesh excitation
        w = 2 * np.pi * fm[:, None] * sw.harmonic[None, :]
        den = omega**2 - w[..., None] ** 2 + 2j * zeta * omega * w[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.where(omega > 0, 1.0 / den, 0.0)  # (S, P+1, K)
        modal_harmonics = np.einsum("jk,sjp,spk->skp", r, sw.excitation_harmonics, h)
    obs_names = tuple(getattr(modal, "obs_names", ()))
    obs_shapes = np.asarray(getattr(modal, "obs_shapes", np.zeros((0, omega.size))), float)
    obs = np.einsum("dk,skp->sdp", obs_shapes.reshape(-1, omega.size), modal_harmonics)
    # linearised contact force about the quasi-static state (e, delta: compressions)
    force = load[None] + kmesh[None] * (sw.dte - ste[None])
    return RunUp(
        speed_rpm=sp, carrier_frequency_hz=fc, mesh_frequency_hz=fm, harmonic=sw.harmonic,
        phase=np.arange(ste.shape[1]) / ste.shape[1], dte=sw.dte,
        dte_harmonics=sw.dte_harmonics, mesh_force=force, modal_harmonics=modal_harmonics,
        obs_names=obs_names, obs_displacement=obs, converged=sw.converged, stable=sw.stable,
        n_iter=sw.n_iter, method=sw.method, excitation_harmonics=sw.excitation_harmonics)


def residual_compliance_of(modal: Any) -> NDArray[np.float64] | None:
    """Static mesh compliance of the modes above a modal basis, if the basis knows the total.

    With ``modal.mesh_compliance_m_per_n`` (2N, 2N), the full model's static compliance
    :math:`R^T K^{-1} R` over the meshes (flexible part), the residual is that minus the kept
    modes' :math:`\\sum_k r_k r_k^T/\\omega_k^2`, symmetrised; None when the basis does not
    carry it. The total of a model with stiffness K and mesh vectors R is
    :func:`static_mesh_compliance` ``(K, R)``.
    """
    total = getattr(modal, "mesh_compliance_m_per_n", None)
    if total is None:
        return None
    total = np.asarray(total, float)
    w = np.asarray(modal.omega_rad_s, float)
    r = np.asarray(modal.r, float)
    flex = w > 0
    kept = (r[:, flex] / w[flex] ** 2) @ r[:, flex].T
    res = total - kept
    return 0.5 * (res + res.T)


def static_mesh_compliance(
    stiffness: ArrayLike, structural_vectors: ArrayLike, *, null_rtol: float = 1e-10,
) -> NDArray[np.float64]:
    """Static compliance of the meshes, :math:`C = R\\,K^{+}R^T` over the flexible part.

    The total static mesh compliance a modal basis needs for ``residual_compliance``
    (:func:`residual_compliance_of`): :math:`C_{ij}` is the deflection of mesh i along its line
    of action under a unit compressive force pair on mesh j. It equals the sum over *all* the
    flexible modes :math:`\\sum_k r_{ik} r_{jk}/\\omega_k^2` of the mass-normalised modes
    (for any mass matrix), since the mesh vectors are orthogonal to the rigid-body modes.

    Parameters
    ----------
    stiffness : array_like or scipy sparse matrix, shape (n_dof, n_dof)
        Symmetric stiffness K with the mean mesh stiffnesses (N/m); it may be singular from
        rigid-body modes (a drive line turning freely, an unsupported housing).
    structural_vectors : array_like, shape (2N, n_dof)
        Rows :math:`R_j^T` (mesh deflection :math:`e_j = R_j^T x`, eq. 23).
    null_rtol : float
        Eigenvalues of K below ``null_rtol * max|eig|`` are rigid-body (null-space) modes.

    Returns
    -------
    ndarray, shape (2N, 2N)
        Symmetric, m/N.

    Raises
    ------
    GearwhineInputError
        When a mesh vector has a component on a rigid-body mode (that mesh would have an
        infinite static compliance: the model lacks a support).

    Notes
    -----
    Dense: an eigendecomposition of K, :math:`C = R V_f \\Lambda_f^{-1} V_f^T R^T` over the
    eigenvectors with non-zero eigenvalue (:math:`K^+`, the Moore–Penrose inverse). For
    :math:`R \\perp \\ker K` every generalised inverse of K gives the same :math:`R K^- R^T`,
    in particular :math:`\\Phi_f\\Omega_f^{-2}\\Phi_f^T` of the mass-normalised flexible modes —
    hence the equality with the modal sum. Cost :math:`O(n_{dof}^3)`: meant for lumped and
    reduced models.
    """
    import scipy.linalg as sla

    k = stiffness.toarray() if hasattr(stiffness, "toarray") else np.asarray(stiffness, float)
    rm = np.atleast_2d(np.asarray(structural_vectors, float))
    if k.ndim != 2 or k.shape[0] != k.shape[1] or rm.shape[1] != k.shape[0]:
        raise GearwhineInputError(
            f"stiffness {k.shape} and structural_vectors {rm.shape} must be (n, n) and (2N, n)")
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(rm))):
        raise GearwhineInputError("stiffness and structural_vectors must be finite")
    scale = float(np.abs(k).max(initial=0.0))
    if not scale > 0 or not np.allclose(k, k.T, rtol=1e-10, atol=1e-12 * scale):
        raise GearwhineInputError("stiffness must be symmetric and non-zero")
    lam, vec = sla.eigh(0.5 * (k + k.T))
    null = np.abs(lam) <= float(null_rtol) * np.abs(lam).max()
    if np.any(lam[~null] < 0):
        raise GearwhineInputError(
            f"stiffness has a negative eigenvalue {lam[~null].min():.3g}: not a stiffness")
    proj = rm @ vec  # (2N, n)
    if np.any(null):
        leak = np.abs(proj[:, null]).max() / max(np.abs(proj).max(), 1e-300)
        if leak > 1e-6:
            raise GearwhineInputError(
                f"a mesh vector moves along a rigid-body mode of the stiffness (relative "
                f"component {leak:.2g}): its static compliance is infinite")
    pf = proj[:, ~null]
    c = (pf / lam[~null]) @ pf.T
    return 0.5 * (c + c.T)


def planet_housing_acceleration(
    runup: RunUp, n_planets: int, *, template: str = "housing@planet{n}"
) -> NDArray[np.complex128]:
    """Acceleration harmonics of the housing point in front of each planet (A_n of eq. 30).

    Returns
    -------
    ndarray, shape (n_speeds, N, P + 1), complex (m/s^2)
    """
    rows = []
    for n in range(int(n_planets)):
        name = template.format(n=n)
        rows.append(runup.response(name, "acceleration")[:, 0])
    return np.stack(rows, axis=1)


def housing_modulation(
    runup: RunUp,
    zr: int,
    planet_angles_rad: Sequence[float],
    *,
    width: float = 1.0,
    sensor_angle_rad: float = 0.0,
    n_sidebands: int | None = None,
    template: str = "housing@planet{n}",
) -> ModulatedSpectrum:
    """Line spectrum of a fixed housing accelerometer over the sweep (eq. 30–32)."""
    a = planet_housing_acceleration(runup, len(planet_angles_rad), template=template)
    a = np.where(runup.converged[:, None, None], a, np.nan)
    return modulated_spectrum(a, zr, planet_angles_rad, runup.carrier_frequency_hz,
                              width=width, sensor_angle_rad=sensor_angle_rad,
                              n_sidebands=n_sidebands)


#: The planet-pass modulation models: the fixed-frame transfer (default) or eq. 30-32's windows.
MODULATIONS = ("transfer", "window")


def auto_dte_basis(modal: Any, modulation: str) -> str:
    """The DTE basis the chain uses: ``"angle-averaged"`` for the fixed-frame transfer on a
    housing that is not axisymmetric (``metadata["housing_support"] == "feet"``), else
    ``"model"`` (docs/simulation.md, "Assumptions and limits")."""
    support = dict(getattr(modal, "metadata", {}) or {}).get("housing_support")
    return "angle-averaged" if modulation == "transfer" and support == "feet" else "model"


def transfer_inputs(runup: RunUp, excitation: Any, n_planets: int
                    ) -> dict[str, NDArray[np.complex128]]:
    """Per-planet inputs of every transfer path (:mod:`~gearwhine.simulate.transfer`).

    ``"sun_mesh"`` / ``"ring_mesh"``: the equivalent mesh excitation (built-in transfer from
    the modal basis); ``"ring_mesh_force"``: the total ring-planet mesh force (the input of a
    housing-alone FRF table). Shapes (n_speeds, N, P + 1), complex, N; NaN where not converged.
    """
    from gearwhine.simulate.transfer import excitation_inputs, mesh_force_harmonics

    fx = np.asarray(runup.excitation_harmonics, complex)
    if fx.size == 0:
        raise GearwhineInputError("the run-up carries no excitation_harmonics (an older "
                                  "result): run it again for the transfer modulation")
    out = excitation_inputs(fx, n_planets)
    k_tab = np.asarray(excitation.k_mesh_n_per_m, float)
    load = np.asarray(excitation.load_n, float)
    out["ring_mesh_force"] = mesh_force_harmonics(
        runup.dte_harmonics, fx, k_tab.mean(axis=1), load.mean(axis=1), n_planets)
    return out


def housing_transfer(
    runup: RunUp,
    excitation: Any,
    modal: Any,
    zr: int,
    planet_angles_rad: Sequence[float],
    sensors: Sequence[Any],
    *,
    transfers: Sequence[Any] | None = None,
    fmax_hz: float | None = None,
) -> dict[str, ModulatedSpectrum]:
    """Line spectra of fixed housing accelerometers over the sweep (fixed-frame transfer).

    Parameters
    ----------
    runup, excitation, modal
        The sweep, its excitation (for the mesh forces) and the modal basis (its transfer
        rings, :func:`gearwhine.simulate.transfer.transfer_from_modal_basis`).
    zr : int
        Ring teeth (mesh frequency in carrier orders).
    planet_angles_rad : sequence of float
    sensors : sequence
        ``(name, angle_deg[, axial_m[, direction]])``, ObservationPoint or channels.
    transfers : sequence of AngularTransfer, optional
        Use these paths instead of the modal basis' (e.g. bring-your-own FRF tables,
        :mod:`gearwhine.io.transfer_h5`); they must know every sensor's name.
    fmax_hz : float, optional
        Lines above it are left 0 (not computed; a waterfall up to ``fmax_hz`` needs none).

    Returns
    -------
    dict of str to ModulatedSpectrum
        One per sensor (eq. T1 of :mod:`~gearwhine.simulate.transfer`).
    """
    from gearwhine.simulate.transfer import (
        fixed_frame_spectrum,
        sensor_spec,
        transfer_from_modal_basis,
    )

    n = len(planet_angles_rad)
    paths = (tuple(transfers) if transfers is not None
             else transfer_from_modal_basis(modal, sensors))
    names = [sensor_spec(s)[0] for s in sensors]
    inputs = transfer_inputs(runup, excitation, n)
    return fixed_frame_spectrum(paths, inputs, zr, planet_angles_rad,
                                runup.carrier_frequency_hz, sensors=names, fmax_hz=fmax_hz)


def radiated_power(
    runup: RunUp,
    surface_shapes: ArrayLike,
    surface_area_m2: ArrayLike,
    critical_hz: float,
    **kwargs: Any,
) -> SoundPower:
    """Sound power from the normal velocity of the radiating patches (eq. 33–35).

    The mean square velocity over the surface is invariant under the carrier rotation for an
    axisymmetric housing, so it is evaluated in the carrier frame without modulation.
    """
    w = 2j * np.pi * runup.freq_hz[:, None, :]
    v = np.where(runup.converged[:, None, None], w * runup.modal_harmonics, np.nan)
    return sound_power_from_modes(v, runup.freq_hz, surface_shapes, surface_area_m2,
                                  critical_hz, **kwargs)


def housing_relative_level(runup: RunUp, modal: Any) -> tuple[float, float]:
    """Largest housing motion relative to the mesh deflections over the converged speeds.

    Returns
    -------
    (accelerometer, surface) : tuple of float
        :math:`\\max_s \\max_{n,p\\ge1}|X_n(p)| / \\max_{j,p\\ge1}|E_j(p)|` for the
        ``housing@planet{n}`` points and for the radiating patches (dimensionless, displacement
        over DTE harmonics). Values near :data:`ROUNDOFF_LEVEL` or below mean the housing
        does not move at all in this model (e.g. the lumped model's rigid ring under in-phase
        planets, which excite only rotational modes): its waterfall and Lw are rounding noise.
        NaN when no speed converged.
    """
    good = np.asarray(runup.converged, bool)
    if not good.any():
        return float("nan"), float("nan")
    e = np.abs(runup.dte_harmonics[good][:, :, 1:]).max(axis=(1, 2), initial=0.0)
    n = np.asarray(modal.r).shape[0] // 2
    rows = [runup.obs_names.index(f"housing@planet{i}") for i in range(n)
            if f"housing@planet{i}" in runup.obs_names]
    obs = np.abs(runup.obs_displacement[good][:, rows, 1:]).max(axis=(1, 2), initial=0.0)
    surf = np.asarray(modal.surface_shapes, float)
    sx = np.einsum("dk,skp->sdp", surf, runup.modal_harmonics[good][:, :, 1:])
    sv = np.abs(sx).max(axis=(1, 2), initial=0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(e > 0, obs / e, np.nan)
        b = np.where(e > 0, sv / e, np.nan)
    if not np.isfinite(a).any():
        return float("nan"), float("nan")
    return float(np.nanmax(a)), float(np.nanmax(b))


@dataclass(frozen=True, slots=True, kw_only=True)
class Whine:
    """The whole chain's result over a sweep: run-up, housing waterfall and sound power.

    Attributes
    ----------
    runup : RunUp
    spectrum : ModulatedSpectrum
        Line spectrum of the fixed housing accelerometer (eq. 30), carrier orders.
    freq_hz : ndarray, shape (F,)
        Waterfall frequency grid (bin centres from 0, Hz).
    waterfall : ndarray, shape (n_speeds, F)
        RMS acceleration per bin (m/s^2); NaN rows where not converged.
    power : SoundPower
    sensor_angle_rad, window_width : float
    housing_level : tuple of float
        :func:`housing_relative_level` (accelerometer points, radiating surface); below
        :data:`ROUNDOFF_LEVEL` the waterfall / Lw are rounding noise (a
        :class:`HousingRoundoffWarning` was issued).
    modulation : {"transfer", "window"}
        The planet-pass model used (``window_width`` applies to ``"window"`` only).
    transfers : tuple of AngularTransfer
        The transfer paths (``"transfer"``), for :func:`synthesize_run`.
    inputs : dict or None
        Their per-planet inputs (:func:`transfer_inputs`).
    sensor_name : str
    """

    runup: RunUp
    spectrum: ModulatedSpectrum
    freq_hz: NDArray[np.float64]
    waterfall: NDArray[np.float64]
    power: SoundPower
    sensor_angle_rad: float
    window_width: float
    housing_level: tuple[float, float] = (float("nan"), float("nan"))
    modulation: str = "window"
    transfers: tuple[Any, ...] = ()
    inputs: Any = None
    sensor_name: str = "housing"
    dte_basis: str = "model"

    def __post_init__(self) -> None:
        object.__setattr__(self, "freq_hz", _ro(self.freq_hz))
        object.__setattr__(self, "waterfall", _ro(self.waterfall))


def simulate_whine(
    gearset: Any,
    excitation: Any,
    modal: Any,
    speeds_rpm: ArrayLike,
    *,
    critical_hz: float,
    n_harmonics: int | None = None,
    method: Method = "gmres",
    stability: Stability = "hill",
    window_width: float = 1.0,
    sensor_angle_rad: float = 0.0,
    n_sidebands: int | None = None,
    modulation: Literal["transfer", "window"] = "transfer",
    sensor_axial_position_m: float | None = None,
    sensor_direction: Any = "radial",
    transfers: Sequence[Any] | None = None,
    dte_basis: Literal["auto", "model", "angle-averaged"] = "auto",
    freq_resolution_hz: float = 5.0,
    fmax_hz: float | None = None,
    radiation_model: str = "power",
    radiation_exponent: float = 2.0,
    residual_compliance: ArrayLike | Literal["auto"] | None = "auto",
    progress: Callable[[int, int], None] | None = None,
) -> Whine:
    """Run-up → modulated housing acceleration waterfall → sound power (the whole chain).

    Parameters
    ----------
    gearset, excitation, modal, speeds_rpm
        As :func:`run_up`; ``gearset.planet_angles_rad`` sets the planet-pass windows.
    critical_hz : float
        Critical frequency of the radiating housing (eq. 36).
    window_width, sensor_angle_rad, n_sidebands
        Planet-pass windows (:func:`~gearwhine.simulate.modulation.modulated_spectrum`);
        ``sensor_angle_rad`` is the accelerometer's angle for both models.
    modulation : {"transfer", "window"}
        ``"transfer"`` (default): planets moving past a fixed sensor through the housing's
        transfer (:mod:`~gearwhine.simulate.transfer`); ``"window"``: eq. 30-32 literally,
        Hann windows ``window_width`` T_c/N wide on the ``housing@planet{n}`` points.
    sensor_axial_position_m, sensor_direction
        Accelerometer axial position (m from the input face; None = the ring's centre) and
        direction (``"radial"``, ``"tangential"``, ``"axial"``, ``"x"``, ``"y"`` or a 3-vector)
        for ``"transfer"``; the modal basis must have been built with that sensor
        (``build_modal_basis(..., sensors=...)``) unless it is the default radial one.
    transfers : sequence of AngularTransfer, optional
        Bring-your-own transfer paths for ``"transfer"`` (their sensor named ``"housing"``).
    dte_basis : {"auto", "model", "angle-averaged"}
        :func:`run_up`'s; ``"auto"`` = :func:`auto_dte_basis` (angle-averaged for the transfer
        on a foot-mounted housing, so that identical planets stay identical).
    freq_resolution_hz : float
        Waterfall bin width (Hz).
    fmax_hz : float, optional
        Waterfall upper frequency (default the modal basis' ``fmax_hz`` or 10 kHz).
    radiation_model, radiation_exponent
        Radiation factor below the critical frequency
        (:func:`~gearwhine.simulate.acoustics.radiation_factor`).
    """
    if dte_basis == "auto":
        dte_basis = auto_dte_basis(modal, modulation)  # type: ignore[assignment]
    ru = run_up(gearset, excitation, modal, speeds_rpm, n_harmonics=n_harmonics, method=method,
                stability=stability, residual_compliance=residual_compliance,
                progress=progress, dte_basis=dte_basis)
    zr = int(gearset.ring.teeth)
    angles = tuple(float(a) for a in gearset.planet_angles_rad)
    if modulation not in MODULATIONS:
        raise GearwhineInputError(f"modulation={modulation!r} must be one of {MODULATIONS}")
    fmax = float(fmax_hz if fmax_hz is not None else getattr(modal, "fmax_hz", 10_000.0))
    paths: tuple[Any, ...] = ()
    inputs = None
    if modulation == "transfer":
        from gearwhine.simulate.transfer import transfer_from_modal_basis

        sensor = ("housing", math.degrees(sensor_angle_rad), sensor_axial_position_m,
                  sensor_direction)
        paths = (tuple(transfers) if transfers is not None
                 else transfer_from_modal_basis(modal, [sensor]))
        support = dict(getattr(modal, "metadata", {}) or {}).get("housing_support")
        if transfers is None and support == "feet":
            warnings.warn(
                "the built-in transfer applies planet 0's view of the foot-mounted housing to "
                "every planet (the feet turn with the carrier); for the physical transfer use "
                "the housing's own FRFs (--housing-frf, transfer.housing_frf_transfer, or an "
                "FRF table)", UserWarning, stacklevel=2)
        spec = housing_transfer(ru, excitation, modal, zr, angles, [sensor],
                                transfers=paths, fmax_hz=fmax)["housing"]
        inputs = transfer_inputs(ru, excitation, len(angles))
    else:
        spec = housing_modulation(ru, zr, angles, width=window_width,
                                  sensor_angle_rad=sensor_angle_rad, n_sidebands=n_sidebands)
    if not freq_resolution_hz > 0 or not fmax > freq_resolution_hz:
        raise GearwhineInputError(
            f"freq_resolution_hz={freq_resolution_hz} must be > 0 and below fmax_hz={fmax}")
    grid = np.arange(0.0, fmax + 0.5 * freq_resolution_hz, freq_resolution_hz)
    from gearwhine.simulate.modulation import lines_to_grid

    wf = lines_to_grid(spec.freq_hz, spec.rms, grid)
    wf[~ru.converged] = np.nan
    power = radiated_power(ru, modal.surface_shapes, modal.surface_area_m2, critical_hz,
                           model=radiation_model, exponent=radiation_exponent)
    level = housing_relative_level(ru, modal)
    quiet = [what for what, v in zip(("accelerometer", "Lw"), level, strict=True)
             if v < ROUNDOFF_LEVEL]
    if quiet:
        model = str(getattr(modal, "model", "?"))
        # e.g. in-phase planets (the seed set) excite only rotational modes of the lumped model
        why = (" (the lumped model's rigid ring cannot radiate for this phasing: the planets "
               "excite no ring translation)" if model == "lumped" else "")
        warnings.warn(
            f"housing {' and '.join(quiet)} at rounding level ({min(level):.1e} of the mesh "
            f"deflections), not physics{why}; use the full model (--model full)",
            HousingRoundoffWarning, stacklevel=2)
    return Whine(runup=ru, spectrum=spec, freq_hz=grid, waterfall=wf, power=power,
                 sensor_angle_rad=float(sensor_angle_rad), window_width=float(window_width),
                 housing_level=level, modulation=modulation, transfers=paths, inputs=inputs,
                 dte_basis=str(dte_basis))


@dataclass(frozen=True, slots=True, kw_only=True)
class SyntheticRun:
    """A simulated continuous recording of the housing accelerometer with a tacho.

    Attributes
    ----------
    sample_rate_hz : float
    time_s, speed_rpm, acceleration, tacho_v : ndarray, shape (n_t,)
        Time, input speed, housing acceleration (m/s^2), 1-pulse-per-revolution TTL tacho
        on the input (sun) shaft (0 / 5 V, rising edge at each revolution).
    """

    sample_rate_hz: float
    time_s: NDArray[np.float64]
    speed_rpm: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    tacho_v: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("time_s", "speed_rpm", "acceleration", "tacho_v"):
            object.__setattr__(self, name, _ro(getattr(self, name)))


def synthesize_run(
    whine: Whine,
    gearset: Any,
    *,
    duration_s: float,
    sample_rate_hz: float = 25_600.0,
    tacho_high_v: float = 5.0,
    tacho_duty: float = 0.1,
) -> SyntheticRun:
    """Continuous housing acceleration along the sweep (quasi-stationary synthesis).

    The speed rises linearly in time from the first to the last speed of the sweep (constant
    for a single speed). At each sample the planets' mesh-harmonic coefficients are
    interpolated between the sweep's converged, stable speeds; the mesh phase and carrier angle
    are the time integrals of the mesh and carrier frequencies, and eq. 30 is evaluated with
    :func:`~gearwhine.simulate.modulation.modulated_signal` (``whine.modulation ==
    "window"``) or the fixed-frame lines (T1) with
    :func:`~gearwhine.simulate.transfer.fixed_frame_signal` (``"transfer"``, their amplitudes
    interpolated between the converged speeds). Harmonics above the Nyquist
    frequency are left out (an ideal anti-alias filter). For non-stationary dynamics, use
    :func:`gearwhine.simulate.timeint.integrate_newmark` with a phase history instead.
    """
    from gearwhine.simulate.modulation import modulated_signal

    ru = whine.runup
    fs = float(sample_rate_hz)
    dur = float(duration_s)
    if not fs > 0 or not dur > 0:
        raise GearwhineInputError(f"{sample_rate_hz=} and {duration_s=} must be > 0")
    zs, zr = int(gearset.sun.teeth), int(gearset.ring.teeth)
    n = len(gearset.planet_angles_rad)
    good = ru.good & np.isfinite(ru.modal_harmonics).all(axis=(1, 2))
    if not good.any():
        raise GearwhineInputError("no converged, stable speed to synthesise a recording from")
    a = planet_housing_acceleration(ru, n)[good]  # (G, N, P+1)
    sp_good = ru.speed_rpm[good]
    n_t = int(round(dur * fs))
    t = np.arange(n_t) / fs
    if ru.speed_rpm.size == 1:
        speed = np.full(n_t, ru.speed_rpm[0])
    else:
        speed = ru.speed_rpm[0] + (ru.speed_rpm[-1] - ru.speed_rpm[0]) * t / dur
    f_sun = speed / 60.0
    f_c = f_sun * zs / (zs + zr)
    f_m = zr * f_c
    # phases: trapezoidal integration of the frequencies
    def integ(f):
        out = np.zeros_like(f)
        out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1])) / fs
        return out

    mesh_phase = integ(f_m)
    carrier_angle = 2 * np.pi * integ(f_c)
    sun_rev = integ(f_sun)
    p = np.arange(a.shape[2])
    acc = np.empty(n_t)
    chunk = 8192
    order = np.argsort(sp_good)
    sp_sorted, a_sorted = sp_good[order], a[order]
    for i0 in range(0, n_t if whine.modulation == "window" else 0, chunk):
        sl = slice(i0, min(n_t, i0 + chunk))
        s = speed[sl]
        idx = np.clip(np.searchsorted(sp_sorted, s) - 1, 0, max(sp_sorted.size - 2, 0))
        if sp_sorted.size > 1:
            w = np.clip((s - sp_sorted[idx]) / (sp_sorted[idx + 1] - sp_sorted[idx]), 0, 1)
            coef = (a_sorted[idx] * (1 - w)[:, None, None]
                    + a_sorted[idx + 1] * w[:, None, None])  # (n, N, P+1)
        else:
            coef = np.broadcast_to(a_sorted[0], (s.size,) + a_sorted.shape[1:])
        nyq = p[None, :] * f_m[sl, None] < 0.5 * fs  # (n, P+1)
        coef = np.where(nyq[:, None, :], coef, 0.0)
        acc[sl] = modulated_signal(np.moveaxis(coef, 0, -1), mesh_phase[sl], carrier_angle[sl],
                                   gearset.planet_angles_rad, width=whine.window_width,
                                   sensor_angle_rad=whine.sensor_angle_rad)
    if whine.modulation == "transfer":
        from gearwhine.simulate.transfer import fixed_frame_signal

        inputs = {k: np.asarray(v)[good] for k, v in (whine.inputs or {}).items()}
        acc = fixed_frame_signal(whine.transfers, inputs, zr, gearset.planet_angles_rad,
                                 ru.carrier_frequency_hz[good], mesh_phase, carrier_angle, f_c,
                                 sensor=whine.sensor_name, nyquist_hz=0.5 * fs)
    tacho = np.where(np.mod(sun_rev, 1.0) < tacho_duty, tacho_high_v, 0.0)
    return SyntheticRun(sample_rate_hz=fs, time_s=t, speed_rpm=speed, acceleration=acc,
                        tacho_v=tacho)


_ACOUSTIC_KEYS = {"critical_frequency_hz", "radiating_thickness_mm", "radiation_model",
                  "radiation_exponent"}


def acoustic_setup(gearset: Any) -> dict[str, Any]:
    """Radiation parameters of a gear set's housing (eq. 36), with their provenance.

    The radiating plate is the housing wall: thickness, Young's modulus, Poisson ratio and
    density of H3's housing (:func:`gearwhine.simulate.modal.housing_params_from_gearset`,
    i.e. the ``[housing]`` table or its defaults). An ``[acoustics]`` table may override:
    ``critical_frequency_hz``, ``radiating_thickness_mm``, ``radiation_model``
    ("power" | "unity") and ``radiation_exponent``.

    Returns
    -------
    dict
        ``critical_hz``, ``thickness_m``, ``young_pa``, ``poisson``, ``density_kg_m3``,
        ``model``, ``exponent``, ``source``.
    """
    from gearwhine.simulate.acoustics import critical_frequency_hz
    from gearwhine.simulate.modal import housing_params_from_gearset

    where = str(getattr(gearset, "source", "gear set"))
    table = dict(getattr(gearset, "extra", {}).get("acoustics", {}) or {})
    bad = sorted(set(table) - _ACOUSTIC_KEYS)
    if bad:
        raise GearwhineInputError(
            f"{where}: unknown [acoustics] keys {bad} (known: {sorted(_ACOUSTIC_KEYS)})")
    hp = housing_params_from_gearset(gearset)
    out: dict[str, Any] = {
        "thickness_m": float(hp.wall_thickness_m), "young_pa": float(hp.youngs_modulus_pa),
        "poisson": float(hp.poisson_ratio), "density_kg_m3": float(hp.density_kg_m3),
        "model": str(table.get("radiation_model", "power")),
        "exponent": float(table.get("radiation_exponent", 2.0)),
        "source": "housing wall (eq. 36)",
    }
    if "radiating_thickness_mm" in table:
        out["thickness_m"] = float(table["radiating_thickness_mm"]) * 1e-3
    out["critical_hz"] = critical_frequency_hz(out["young_pa"], out["poisson"],
                                               out["density_kg_m3"], out["thickness_m"])
    if "critical_frequency_hz" in table:
        fc = float(table["critical_frequency_hz"])
        if not fc > 0:
            raise GearwhineInputError(f"{where}: [acoustics] critical_frequency_hz={fc} must "
                                      "be > 0")
        out["critical_hz"] = fc
        out["source"] = "[acoustics] critical_frequency_hz"
    if out["model"] not in ("power", "unity"):
        raise GearwhineInputError(f"{where}: [acoustics] radiation_model={out['model']!r} must "
                                  "be 'power' or 'unity'")
    return out
