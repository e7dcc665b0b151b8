"""Reference time integration of the parametric modal equations (eq. 24–25).

The same equations as :mod:`gearwhine.simulate.spectral`,

.. math::

    \\ddot q + 2\\zeta\\omega\\dot q + \\omega^2 q + r^T\\,\\mathrm{diag}(g(t))\\,r\\,q
    = r^T\\,(k(t)\\,\\delta(t)),

integrated in the time domain, for validation of the spectral solver and for the speed
comparison (``bench/runup.py``). The mesh stiffness and STE are given as tables over one mesh
period and are read at a *mesh phase* :math:`\\varphi(t)` (in mesh cycles), so the integrator
also runs non-stationary cases (a speed ramp) — :func:`integrate_newmark` with
``mesh_phase=callable``.

Two schemes:

* :func:`integrate_newmark` — Newmark's average-acceleration scheme (trapezoidal rule,
  unconditionally stable, second order; Newmark 1959, J Eng Mech Div 85:67). The time-varying
  stiffness has rank ``n_meshes``, so each step is a diagonal solve plus an
  ``n_meshes x n_meshes`` Woodbury correction: O(n_modes) per step, vectorised over a batch of
  independent runs.
* ``method="ivp"`` of :func:`steady_state_response` — scipy's DOP853 (8th order, adaptive) on
  the first-order system, for small systems and tight tolerances (the single-DOF checks).

:func:`steady_state_response` runs from the quasi-static state at t = 0 until the response over
one period stops changing (the estimated remaining transient, from the observed contraction
between periods, is below ``tol``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from gearwhine._arrays import readonly_copy as _ro
from gearwhine.errors import GearwhineInputError
from gearwhine.simulate.spectral import _check_inputs, evaluate_harmonics, harmonic_spectrum

__all__ = [
    "MeshTables",
    "TimeResponse",
    "SteadyStateResponse",
    "integrate_newmark",
    "steady_state_response",
    "newmark_oversample",
]

Interpolation = Literal["trig", "linear"]


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshTables:
    """Mesh stiffness and STE over one mesh period, readable at any mesh phase.

    Parameters
    ----------
    k_mesh : ndarray, shape (n_meshes, n_samples)
        Stiffness at phases ``i / n_samples`` (N/m).
    ste : ndarray, shape (n_meshes, n_samples)
        STE at the same phases (m).
    interpolation : {"trig", "linear"}
        "trig": the trigonometric interpolant of the samples (what the spectral solver uses);
        "linear": periodic linear interpolation (cheaper for long ramps).
    """

    k_mesh: NDArray[np.float64]
    ste: NDArray[np.float64]
    interpolation: Interpolation = "trig"

    def __post_init__(self) -> None:
        k = np.asarray(self.k_mesh, float)
        d = np.asarray(self.ste, float)
        if k.ndim != 2 or k.shape != d.shape or k.shape[1] < 2:
            raise GearwhineInputError(
                f"k_mesh {k.shape} and ste {d.shape} must both be (n_meshes, n_samples >= 2)")
        if self.interpolation not in ("trig", "linear"):
            raise GearwhineInputError(f"interpolation={self.interpolation!r} must be trig|linear")
        object.__setattr__(self, "k_mesh", _ro(k))
        object.__setattr__(self, "ste", _ro(d))

    @property
    def k_mean(self) -> NDArray[np.float64]:
        """Mean stiffness per mesh (N/m), shape (n_meshes,)."""
        return self.k_mesh.mean(axis=1)

    def at(self, phase_cycles: ArrayLike) -> tuple[NDArray, NDArray]:
        """(g, k * delta) at the phases: fluctuating stiffness and force, (n_meshes, n_t)."""
        ph = np.asarray(phase_cycles, float)
        if self.interpolation == "trig":
            ck = harmonic_spectrum(self.k_mesh)
            cd = harmonic_spectrum(self.ste)
            k = evaluate_harmonics(ck, ph)
            d = evaluate_harmonics(cd, ph)
        else:
            n = self.k_mesh.shape[1]
            x = np.mod(ph, 1.0) * n
            i0 = np.floor(x).astype(int) % n
            w = x - np.floor(x)
            i1 = (i0 + 1) % n
            k = self.k_mesh[:, i0] * (1 - w) + self.k_mesh[:, i1] * w
            d = self.ste[:, i0] * (1 - w) + self.ste[:, i1] * w
        return k - self.k_mean[:, None], k * d


@dataclass(frozen=True, slots=True, kw_only=True)
class TimeResponse:
    """Time histories from :func:`integrate_newmark` (batch axis first).

    Attributes
    ----------
    time_s : ndarray, shape (n_batch, n_rec)
    dte : ndarray, shape (n_batch, n_meshes, n_rec)
        e = r q (m).
    displacement, velocity, acceleration : ndarray, shape (n_batch, n_out, n_rec)
        ``outputs @ q`` and its derivatives (m, m/s, m/s^2), empty when no outputs were asked.
    q, v, a : ndarray, shape (n_batch, n_modes)
        Final modal state (to continue an integration).
    """

    time_s: NDArray[np.float64]
    dte: NDArray[np.float64]
    displacement: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("time_s", "dte", "displacement", "velocity", "acceleration", "q", "v", "a"):
            object.__setattr__(self, name, _ro(getattr(self, name)))


def _quasi_static(omega, r, g0, f0):
    """q solving (Lambda + r^T diag(g0) r) q = r^T f0 for each batch member; (B, K)."""
    b = g0.shape[0]
    kmat = np.diag(omega**2)[None] + np.einsum("jk,bj,jl->bkl", r, g0, r)
    rhs = np.einsum("jk,bj->bk", r, f0)
    flex = omega > 0
    q = np.zeros((b, omega.size))
    if flex.any():
        q[:, flex] = np.linalg.solve(kmat[:, flex][:, :, flex], rhs[:, flex][..., None])[..., 0]
    return q


def integrate_newmark(
    omega_rad_s: ArrayLike,
    zeta: ArrayLike,
    r: ArrayLike,
    tables: MeshTables,
    *,
    dt: ArrayLike,
    n_steps: int,
    mesh_phase: Callable[[NDArray], NDArray] | ArrayLike,
    outputs: ArrayLike | None = None,
    q0: ArrayLike | None = None,
    v0: ArrayLike | None = None,
    t0: float = 0.0,
    record_every: int = 1,
    record_from: int = 0,
) -> TimeResponse:
    """Integrate the parametric modal equations with Newmark's average-acceleration scheme.

    Parameters
    ----------
    omega_rad_s, zeta : array_like, shape (n_modes,)
    r : array_like, shape (n_meshes, n_modes)
    tables : MeshTables
        k_j(φ) and δ_j(φ) over one mesh period.
    dt : float or array_like, shape (n_batch,)
        Time step per batch member (s).
    n_steps : int
        Number of steps.
    mesh_phase : callable or array_like
        Either ``f(t) -> phase`` with ``t`` of shape (n_batch, n_t) returning mesh cycles of the
        same shape (any speed history, e.g. a ramp), or the mesh frequencies (Hz), shape
        (n_batch,), for constant speed (φ = f t).
    outputs : array_like, shape (n_out, n_modes), optional
        Observation shapes; their displacement, velocity and acceleration are recorded.
    q0, v0 : array_like, shape (n_batch, n_modes), optional
        Initial modal state; default the quasi-static state at t0 with zero velocity.
    t0 : float
        Start time (s).
    record_every, record_from : int
        Record every ``record_every``-th step from step ``record_from`` (step 0 is t0).

    Returns
    -------
    TimeResponse
    """
    omega, zeta, r, _, _ = _check_inputs(omega_rad_s, zeta, r, tables.k_mesh, tables.ste)
    h = np.atleast_1d(np.asarray(dt, float))
    if np.any(~(h > 0)):
        raise GearwhineInputError(f"dt={dt} must be > 0")
    nb = h.size
    nk = omega.size
    m = r.shape[0]
    n_steps = int(n_steps)
    if n_steps < 1:
        raise GearwhineInputError(f"{n_steps=} must be >= 1")
    if callable(mesh_phase):
        phase_fn = mesh_phase
    else:
        fm = np.broadcast_to(np.asarray(mesh_phase, float), (nb,)).copy()

        def phase_fn(t):
            return fm[:, None] * t
    s_out = np.zeros((0, nk)) if outputs is None else np.asarray(outputs, float)
    if s_out.ndim != 2 or s_out.shape[1] != nk:
        raise GearwhineInputError(f"outputs has shape {s_out.shape}, expected (n_out, {nk})")
    beta, gamma = 0.25, 0.5
    c = 2 * zeta * omega
    dvec = 1.0 + gamma * h[:, None] * c[None] + beta * h[:, None] ** 2 * omega[None] ** 2
    dinv = 1.0 / dvec  # (B, K)
    u = r.T  # (K, m)
    wmat = np.einsum("km,bk,kn->bmn", u, dinv, u)  # U^T D^-1 U, (B, m, m)
    eye = np.eye(m)

    def loads(step0, nst):
        t = t0 + h[:, None] * np.arange(step0, step0 + nst)[None]
        ph = np.asarray(phase_fn(t), float)
        g, f = tables.at(ph.reshape(-1))
        return (g.reshape(m, nb, nst).transpose(1, 0, 2), f.reshape(m, nb, nst).transpose(1, 0, 2))

    chunk = 4096
    g_c, f_c = loads(0, min(chunk, n_steps + 1))
    if q0 is None:
        q = _quasi_static(omega, r, g_c[:, :, 0], f_c[:, :, 0])
    else:
        q = np.broadcast_to(np.asarray(q0, float), (nb, nk)).copy()
    v = np.zeros((nb, nk)) if v0 is None else np.broadcast_to(np.asarray(v0, float),
                                                                (nb, nk)).copy()
    # initial acceleration from the equation of motion
    g0, f0 = g_c[:, :, 0], f_c[:, :, 0]
    a = (np.einsum("jk,bj->bk", r, f0) - c * v - omega**2 * q
         - np.einsum("jk,bj->bk", r, g0 * np.einsum("jk,bk->bj", r, q)))
    rec_idx = np.arange(record_from, n_steps + 1, record_every)
    nrec = rec_idx.size
    t_rec = t0 + h[:, None] * rec_idx[None]
    e_rec = np.empty((nb, m, nrec))
    y_rec = np.empty((3, nb, s_out.shape[0], nrec))
    ri = 0

    def record(step):
        nonlocal ri
        if ri < nrec and rec_idx[ri] == step:
            e_rec[:, :, ri] = q @ u
            if s_out.shape[0]:
                y_rec[0, :, :, ri] = q @ s_out.T
                y_rec[1, :, :, ri] = v @ s_out.T
                y_rec[2, :, :, ri] = a @ s_out.T
            ri += 1

    record(0)
    base = 0
    hh = h[:, None]
    for step in range(1, n_steps + 1):
        lo = step - base
        if lo >= g_c.shape[2]:
            base = step
            g_c, f_c = loads(step, min(chunk, n_steps + 1 - step))
            lo = 0
        g1 = g_c[:, :, lo]
        f1 = f_c[:, :, lo]
        pred_q = q + hh * v + (0.5 - beta) * hh**2 * a
        pred_v = v + (1 - gamma) * hh * a
        e_pred = pred_q @ u
        rhs = f1 @ u.T - c * pred_v - omega**2 * pred_q - (g1 * e_pred) @ u.T
        # (D + beta h^2 U G U^T) a = rhs, Woodbury with G possibly singular
        y = dinv * rhs
        gs = beta * h[:, None] ** 2 * g1  # (B, m)
        inner = eye[None] + wmat * gs[:, None, :]
        z = np.linalg.solve(inner, (y @ u)[..., None])[..., 0]
        a_new = y - dinv * ((gs * z) @ u.T)
        q = pred_q + beta * hh**2 * a_new
        v = pred_v + gamma * hh * a_new
        a = a_new
        record(step)
    return TimeResponse(time_s=t_rec, dte=e_rec, displacement=y_rec[0], velocity=y_rec[1],
                        acceleration=y_rec[2], q=q, v=v, a=a)


@dataclass(frozen=True, slots=True, kw_only=True)
class SteadyStateResponse:
    """Steady-state DTE over one mesh period from time integration.

    Attributes
    ----------
    mesh_frequency_hz : ndarray, shape (n_speeds,)
    dte : ndarray, shape (n_speeds, n_meshes, n_samples)
        DTE at the input sample phases over the last period (m).
    n_periods : ndarray of int, shape (n_speeds,)
        Periods integrated.
    converged : ndarray of bool, shape (n_speeds,)
        The transient estimate fell below ``tol``.
    elapsed_s : float
        Wall time of the integration.
    method : str
    """

    mesh_frequency_hz: NDArray[np.float64]
    dte: NDArray[np.float64]
    n_periods: NDArray[np.int64]
    converged: NDArray[np.bool_]
    elapsed_s: float
    method: str

    def __post_init__(self) -> None:
        for name in ("mesh_frequency_hz", "dte", "n_periods", "converged"):
            object.__setattr__(self, name, _ro(getattr(self, name)))

    @property
    def dte_rms(self) -> NDArray[np.float64]:
        """RMS of the fluctuating DTE per speed and mesh (m), (n_speeds, n_meshes)."""
        return self.dte.std(axis=-1)


def _transient_done(hist: list[float], tol: float) -> bool:
    """Remaining transient from the last period changes (geometric contraction estimate)."""
    if len(hist) < 3:
        return False
    d = np.asarray(hist[-3:])
    if d[-1] == 0:
        return True
    rho = float(np.max(d[1:] / np.maximum(d[:-1], 1e-300)))
    if rho >= 1.0:
        return False
    return d[-1] * rho / (1 - rho) < tol and d[-1] < tol


#: Smallest default Newmark oversampling (steps per STE sample).
MIN_OVERSAMPLE = 8


def newmark_oversample(
    omega_rad_s: ArrayLike, zeta: ArrayLike, n_samples: int, mesh_frequency_hz: ArrayLike,
) -> int:
    """Newmark steps per STE sample so that no resonance in the forcing band is detuned.

    The average-acceleration scheme is exact in amplitude but lengthens the period of a mode
    by :math:`(\\omega h)^2/12` (Newmark 1959; Hughes 1987, *The Finite Element Method*, §9.3).
    A mode hit by a mesh harmonic at resonance is detuned by that relative amount d, which
    changes that harmonic's complex response by about :math:`d/\\zeta` (its amplitude only by
    :math:`(d/\\zeta)^2/2`, but the waveform by the phase). The step is chosen so that
    :math:`(\\omega_{top} h)^2/12 \\le \\zeta_{min}/30` (≈ 3 % complex error of a harmonic at an
    exact resonance) for the highest mode that the forcing can reach, :math:`\\omega_{top} =
    \\min(\\max_k\\omega_k, (n_{samples}/2)\\,\\Omega)` — modes above the last STE harmonic
    respond quasi-statically, where the period error does not matter — and never fewer than
    :data:`MIN_OVERSAMPLE` steps per sample (8 steps per period of the highest STE harmonic
    that the sample grid holds, to follow the trigonometric interpolant between samples).

    Parameters
    ----------
    omega_rad_s, zeta : array_like, shape (n_modes,)
        Natural angular frequencies (rad/s) and damping ratios; rigid-body modes are ignored,
        and ζ is floored at 1e-3.
    n_samples : int
        STE samples per mesh period.
    mesh_frequency_hz : array_like
        Mesh frequencies of the batch (the lowest one decides: one step size per batch).

    Returns
    -------
    int
        The oversampling factor (steps per mesh period = it times ``n_samples``).
    """
    w = np.asarray(omega_rad_s, float).reshape(-1)
    z = np.asarray(zeta, float).reshape(-1)
    flex = w > 0
    fm = float(np.min(np.asarray(mesh_frequency_hz, float)))
    ns = int(n_samples)
    if not flex.any() or not fm > 0 or ns < 1:
        return MIN_OVERSAMPLE
    z_min = max(float(z[flex].min()), 1e-3)
    theta = np.sqrt(12.0 * z_min / 30.0)  # largest admissible omega h
    w_top = min(float(w[flex].max()), 2 * np.pi * fm * (ns / 2))
    steps = w_top / (fm * theta)  # steps per mesh period: T / h with h = theta / w_top
    return max(MIN_OVERSAMPLE, int(np.ceil(steps / ns)))


def steady_state_response(
    omega_rad_s: ArrayLike,
    zeta: ArrayLike,
    r: ArrayLike,
    k_mesh: ArrayLike,
    ste: ArrayLike,
    mesh_frequency_hz: ArrayLike,
    *,
    method: Literal["newmark", "ivp"] = "newmark",
    oversample: int | None = None,
    tol: float = 1e-4,
    max_periods: int = 5000,
    periods_per_check: int = 1,
    rtol: float = 1e-11,
) -> SteadyStateResponse:
    """Time-integrate eq. 25 from the quasi-static state to the periodic steady state.

    Parameters
    ----------
    omega_rad_s, zeta, r, k_mesh, ste
        As :func:`gearwhine.simulate.spectral.solve_parametric`.
    mesh_frequency_hz : array_like, shape (n_speeds,) or scalar
        Constant mesh frequencies (Hz), > 0. Newmark runs them as one vectorised batch.
    method : {"newmark", "ivp"}
        Newmark average acceleration with ``oversample * n_samples`` steps per period, or
        scipy's DOP853 with relative tolerance ``rtol`` (small systems).
    oversample : int, optional
        Newmark steps per STE sample; default :func:`newmark_oversample` (period error of the
        highest mode the forcing reaches below a tenth of its damping ratio, at least
        :data:`MIN_OVERSAMPLE`). The former fixed 4 detuned the 8.4 kHz modes of the seed set's
        lumped model at a 300 Hz mesh by 4 % (twice their half-width ζ = 2 %).
    tol : float
        Stop when the estimated remaining transient, relative to the response, is below tol.
    max_periods : int
        Give up (``converged=False``) after this many periods.
    periods_per_check : int
        Periods integrated between two steady-state checks.

    Returns
    -------
    SteadyStateResponse
    """
    omega, zeta, r, k_mesh, ste = _check_inputs(omega_rad_s, zeta, r, k_mesh, ste)
    fm = np.atleast_1d(np.asarray(mesh_frequency_hz, float))
    if np.any(~(fm > 0)):
        raise GearwhineInputError(f"mesh_frequency_hz={mesh_frequency_hz} must be > 0")
    tables = MeshTables(k_mesh=k_mesh, ste=ste, interpolation="trig")
    m, ns = k_mesh.shape
    t_start = time.perf_counter()
    if method == "newmark":
        if oversample is None:
            oversample = newmark_oversample(omega, zeta, ns, fm)
        if int(oversample) < 1:
            raise GearwhineInputError(f"oversample={oversample} must be >= 1")
        spp = int(oversample) * ns
        h = 1.0 / fm / spp
        nb = fm.size
        q = v = None
        last = None
        hist: list[list[float]] = [[] for _ in range(nb)]
        done = np.zeros(nb, bool)
        out = np.empty((nb, m, ns))
        nper = np.zeros(nb, int)
        periods = 0
        while periods < max_periods and not done.all():
            npc = int(periods_per_check)
            res = integrate_newmark(
                omega, zeta, r, tables, dt=h, n_steps=npc * spp, mesh_phase=fm,
                q0=q, v0=v, t0=0.0, record_every=int(oversample),
                record_from=(npc - 1) * spp)
            # each call spans whole periods, so restarting the clock at t0 = 0 keeps the phase
            q, v = res.q, res.v
            cur = res.dte[:, :, :ns]
            periods += npc
            if last is not None:
                num = np.linalg.norm((cur - last).reshape(nb, -1), axis=1)
                den = np.linalg.norm((cur - cur.mean(-1, keepdims=True)).reshape(nb, -1), axis=1)
                for b in range(nb):
                    if not done[b]:
                        hist[b].append(float(num[b] / max(den[b], 1e-300)))
                        if _transient_done(hist[b], tol):
                            done[b] = True
                            out[b] = cur[b]
                            nper[b] = periods
            last = cur
        for b in range(nb):
            if not done[b]:
                out[b] = last[b]
                nper[b] = periods
        return SteadyStateResponse(mesh_frequency_hz=fm, dte=out, n_periods=nper, converged=done,
                                   elapsed_s=time.perf_counter() - t_start, method=method)
    if method != "ivp":
        raise GearwhineInputError(f"method={method!r} must be 'newmark' or 'ivp'")
    out = np.empty((fm.size, m, ns))
    nper = np.zeros(fm.size, int)
    conv = np.zeros(fm.size, bool)
    nk = omega.size
    ck = harmonic_spectrum(k_mesh)
    cd = harmonic_spectrum(ste)
    kbar = ck[:, 0].real
    # keep the harmonics up to the last one above rounding (exact; fewer terms per call)
    for name in ("ck", "cd"):
        c = locals()[name]
        big = np.flatnonzero(np.abs(c).max(axis=0) > 1e-14 * np.abs(c).max())
        last = int(big.max()) + 1 if big.size else 1
        if name == "ck":
            ck = c[:, :last]
        else:
            cd = c[:, :last]
    pk = np.arange(ck.shape[1])
    pd = np.arange(cd.shape[1])
    k0, d0 = ck[:, 0].real, cd[:, 0].real
    for b, f in enumerate(fm):
        period = 1.0 / f

        def rhs(t, y, f=f):
            ph = 2 * np.pi * np.mod(f * t, 1.0)
            kk = 2.0 * (ck @ np.exp(1j * ph * pk)).real - k0
            dd = 2.0 * (cd @ np.exp(1j * ph * pd)).real - d0
            qq, vv = y[:nk], y[nk:]
            e = r @ qq
            acc = r.T @ (kk * dd) - 2 * zeta * omega * vv - omega**2 * qq - r.T @ ((kk - kbar) * e)
            return np.concatenate([vv, acc])

        g0, f0 = tables.at(np.zeros(1))
        y = np.concatenate([_quasi_static(omega, r, g0.T, f0.T)[0], np.zeros(nk)])
        hist_b: list[float] = []
        last = None
        periods = 0
        t_eval = np.arange(ns + 1) / ns * period
        while periods < max_periods:
            sol = solve_ivp(rhs, (0.0, period), y, method="DOP853", rtol=rtol,
                            atol=rtol * max(np.abs(y).max(), 1e-30), t_eval=t_eval,
                            dense_output=False)
            cur = r @ sol.y[:nk, :ns]
            y = sol.y[:, -1]
            periods += 1
            if last is not None:
                num = np.linalg.norm(cur - last)
                den = np.linalg.norm(cur - cur.mean(-1, keepdims=True))
                hist_b.append(float(num / max(den, 1e-300)))
                if _transient_done(hist_b, tol):
                    conv[b] = True
                    break
            last = cur
        out[b] = cur
        nper[b] = periods
    return SteadyStateResponse(mesh_frequency_hz=fm, dte=out, n_periods=nper, converged=conv,
                               elapsed_s=time.perf_counter() - t_start, method=method)
