#!/usr/bin/env python3
"""Make the recordings of the neufond2019 virtual bench (synthetic, deterministic, seeded).

What this is
------------
There is no real bench data in the repository. This script plays the part of a test bench: it
produces run-up recordings of the Neufond et al. 2019 planetary set (DOI
10.1177/0954406219853313) at several output torques, with housing accelerometers at different
angles and a tacho on the input shaft, from a model that has the simulation chain's physics
but is *independent of its spectral solver and of the fixed-frame transfer's angular Fourier
series* (``gearwhine.simulate.spectral``, ``gearwhine.simulate.transfer``):

* the parametric modal equations (eq. 25) are integrated **in time**, step by step, with the
  exact first-order-hold discretisation of each modal oscillator and an implicit (per step,
  2N x 2N) solve of the mesh-stiffness coupling; no harmonic balance, no fixed point, no
  stationarity assumption: the speed changes continuously along the ramp and the mesh phase is
  the integral of the speed; the modes above the basis enter through their static mesh
  compliance (residual flexibility, the same physics as the simulation's ``run_up``);
* the speed ramp is non-linear (an S-shaped ramp with a speed-control ripple);
* the planets move past the sensors in time, as moving loads on the fixed housing: at every
  integration step each planet's two mesh inputs (the equivalent mesh excitation of eq. 25,
  the same input the modes above see) act at the planet's instantaneous ring angle
  theta_n(t) = psi_n + theta_c(t), and each sensor (angle, axial position and direction read
  from campaign.toml, the same sensors the simulation reads) answers through the housing's
  modes: one oscillator per mode and sensor, driven sample by sample by the mode's
  participation at the moving load point times its shape at the sensor, plus the static
  residual of the modes above the basis (second time derivative by finite differences). The
  participations round the housing come from the basis' transfer rings (outer-surface nodes
  at the sensor's axial level and direction) and are interpolated at the planets' angles by
  periodic cubic splines. No window, no angular Fourier series, no line-by-line frequency
  evaluation: every line is answered at its own fixed-frame frequency because the housing
  oscillators run in fixed time (the brute-force moving-load reference of
  ``tests/simulate/test_transfer.py``, here on the FE housing, along a speed ramp). Both
  paths of each planet: its ring mesh and its sun mesh, whose forces reach the housing through
  the coupled modes (the sun and carrier bearings sit in the housing's bores). The mapping
  from the basis' carrier-frame rings to a moving load needs the axisymmetric housing
  (``support = "flange"``, the bundled set's), the paper's assumption and the simulation's;
* the as-built set has per-planet manufacturing errors: tangential pin-position errors (through
  the multi-mesh contact: unequal load sharing, eq. 9-18) and planet run-out (a once-per-planet-
  revolution transmission error added to each planet's two meshes in time), which the paper
  expects to add sidebands;
* the as-built structure differs slightly from the design model (documented "truth" below);
* accelerometer noise, 16-bit quantisation, tacho edge jitter.

Everything random is seeded (noise, jitter): running the script twice gives the same signals,
to the round-off of the FE eigen-solver (its Lanczos start vector is not fixed).

Usage::

    python3 campaigns/neufond2019-virtual-bench/make_virtual_bench.py [--out DIR] [--quick]

It writes ``runup_050Nm.h5``, ``runup_100Nm.h5`` (gearwhine's HDF5 recording layout,
``docs/formats.md``) and ``truth.json`` (the hidden as-built parameters) beside itself.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import linalg, signal

__all__ = [
    "speed_ramp_rpm",
    "shaft_angle_rad",
    "fourier_table",
    "eval_fourier_table",
    "discretise_modes",
    "integrate_modal",
    "residual_mesh_compliance",
    "oscillator_filters",
    "second_derivative",
    "periodic_spline",
    "sensor_influence_rings",
    "moving_load_acceleration",
    "foh_equalise",
    "campaign_sensors",
    "TRUTH",
    "TRUTH_NOTES",
    "tacho_waveform",
]


# --------------------------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------------------------
def speed_ramp_rpm(
    t_s: NDArray[np.float64], *, rpm_start: float, rpm_end: float, duration_s: float,
    ripple_rpm: float = 0.0, ripple_hz: float = 1.3, settle_s: float = 0.0,
) -> NDArray[np.float64]:
    """A non-linear run-up: ``rpm_start`` held for ``settle_s``, then an S-shaped ramp.

    ``s(tau) = tau - 0.12 sin(2 pi tau) / (2 pi)`` on ``tau = (t - settle) / (duration -
    settle)`` (slow at both ends, monotonic because ds/dtau = 1 - 0.12 cos >= 0.88), plus a
    speed-control ripple ``ripple_rpm sin(2 pi ripple_hz t)`` faded in and out with the ramp.
    """
    t = np.asarray(t_s, dtype=np.float64)
    span = duration_s - settle_s
    tau = np.clip((t - settle_s) / span, 0.0, 1.0)
    s = tau - 0.12 * np.sin(2 * np.pi * tau) / (2 * np.pi)
    fade = np.sin(np.pi * tau) ** 2
    return rpm_start + (rpm_end - rpm_start) * s + ripple_rpm * fade * np.sin(
        2 * np.pi * ripple_hz * t)


def shaft_angle_rad(rpm: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """Angle of a shaft, rad, from its speed (trapezoidal integral, 0 at the first sample)."""
    w = np.asarray(rpm, dtype=np.float64) * (2 * np.pi / 60.0)
    out = np.empty_like(w)
    out[0] = 0.0
    np.cumsum(0.5 * (w[1:] + w[:-1]) * dt_s, out=out[1:])
    return out


# --------------------------------------------------------------------------------------------
# periodic excitation tables (one mesh period) evaluated at any mesh phase
# --------------------------------------------------------------------------------------------
def fourier_table(values: NDArray[np.float64], n_harmonics: int) -> NDArray[np.complex128]:
    """Complex Fourier coefficients c_0..c_H of tables sampled uniformly over one period.

    ``values`` (n_rows, n_pos) -> (n_rows, H+1) with ``x(phi) = Re(sum_h c_h e^{2 pi i h phi})``
    (c_0 real mean, c_h = 2 X_h / n_pos for h >= 1). Truncating at H band-limits the
    excitation so that its time samples do not alias (H * f_mesh_max < f_integration / 2).
    """
    v = np.asarray(values, dtype=np.float64)
    spec = np.fft.rfft(v, axis=-1) / v.shape[-1]
    h = min(int(n_harmonics), spec.shape[-1] - 1)
    c = spec[:, : h + 1].copy()
    c[:, 1:] *= 2.0
    return c


def eval_fourier_table(
    coeffs: NDArray[np.complex128], phase_cycles: NDArray[np.float64],
    *, mesh_frequency_hz: NDArray[np.float64] | None = None,
    f_pass_hz: float = 16_000.0, f_stop_hz: float = 24_000.0, chunk: int = 1 << 16,
) -> NDArray[np.float64]:
    """Evaluate ``Re(sum_h w_h c_rh exp(2 pi i h phase))`` -> (n_rows, n_t).

    Without ``mesh_frequency_hz`` every harmonic has weight 1. With it (the instantaneous mesh
    frequency at each sample), the excitation is band-limited *in frequency*, not in harmonic
    count: harmonic h weighs 1 below ``f_pass_hz``, 0 above ``f_stop_hz`` and a raised cosine
    in between, evaluated sample by sample. So every harmonic that falls in the measured band
    is present at every speed (at 300 rpm the mesh is 108 Hz and harmonic 92 is at 10 kHz),
    and nothing above ``f_stop_hz`` is generated (no aliasing at the integration rate).
    Evaluated in chunks with only the harmonics a chunk needs, by complex recurrence.
    """
    phase = np.asarray(phase_cycles, dtype=np.float64)
    n_rows, n_h = coeffs.shape
    out = np.empty((n_rows, phase.size))
    fm = None if mesh_frequency_hz is None else np.asarray(mesh_frequency_hz, dtype=np.float64)
    for a in range(0, phase.size, chunk):
        b = min(a + chunk, phase.size)
        z1 = np.exp(2j * np.pi * np.mod(phase[a:b], 1.0))
        if fm is None:
            top = n_h - 1
        else:
            f_lo = max(float(fm[a:b].min()), 1e-9)
            top = min(n_h - 1, int(np.floor(f_stop_hz / f_lo)))
        acc = np.repeat(coeffs[:, :1].real, b - a, axis=1)
        zh = np.ones(b - a, dtype=np.complex128)
        for h in range(1, top + 1):
            zh *= z1
            if fm is None:
                w = 1.0
            else:
                x = np.clip((h * fm[a:b] - f_pass_hz) / (f_stop_hz - f_pass_hz), 0.0, 1.0)
                w = 0.5 * (1.0 + np.cos(np.pi * x))
            acc += (coeffs[:, h : h + 1] * (w * zh)[None, :]).real
        out[:, a:b] = acc
    return out


# --------------------------------------------------------------------------------------------
# time integration of the parametric modal equations (eq. 25)
# --------------------------------------------------------------------------------------------
def discretise_modes(
    omega_rad_s: NDArray[np.float64], zeta: NDArray[np.float64], dt_s: float
) -> dict[str, NDArray[np.float64]]:
    """Exact first-order-hold discretisation of q'' + 2 zeta omega q' + omega^2 q = u.

    For a step h with u linear over the step, ``x1 = Phi x0 + M0 u0 + M1 (u1 - u0)`` where
    ``Phi = e^{A h}``, ``M0 = int_0^h e^{A s} B ds`` and ``M1 = (1/h) int_0^h e^{A (h-s)} B s ds``
    are read off the exponential of the augmented matrix [[A, B, 0], [0, 0, 1/h], [0, 0, 0]] h
    (Van Loan 1978). Exact for any h (unconditionally stable, no numerical damping) for
    piecewise-linear inputs; the only discretisation error is the input's linear interpolation.
    """
    w = np.asarray(omega_rad_s, dtype=np.float64)
    z = np.asarray(zeta, dtype=np.float64)
    n = w.size
    aug = np.zeros((n, 4, 4))
    aug[:, 0, 1] = 1.0
    aug[:, 1, 0] = -(w**2)
    aug[:, 1, 1] = -2.0 * z * w
    aug[:, 1, 2] = 1.0
    aug[:, 2, 3] = 1.0 / dt_s
    e = linalg.expm(aug * dt_s)
    return {
        "p11": e[:, 0, 0].copy(), "p12": e[:, 0, 1].copy(),
        "p21": e[:, 1, 0].copy(), "p22": e[:, 1, 1].copy(),
        "mq0": e[:, 0, 2].copy(), "mv0": e[:, 1, 2].copy(),
        "mq1": e[:, 0, 3].copy(), "mv1": e[:, 1, 3].copy(),
    }


def integrate_modal(
    omega_rad_s: NDArray[np.float64],
    zeta: NDArray[np.float64],
    r: NDArray[np.float64],
    k_mesh: NDArray[np.float64],
    ste: NDArray[np.float64],
    dt_s: float,
    obs: NDArray[np.float64],
    *,
    residual_compliance: NDArray[np.float64] | None = None,
    progress=None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Integrate eq. 25 in time: q'' + 2 zeta omega q' + omega^2 q = r^T f,
    f_j = k_j delta_j - g_j e_j, with e = r q + C_res f and g_j = k_j - mean_t(k_j).

    Parameters
    ----------
    omega_rad_s, zeta : (n_modes,)
        Natural angular frequencies (mean mesh stiffness included) and damping ratios.
    r : (n_meshes, n_modes)
        Modal structural vectors r_jk (mass-normalised modes).
    k_mesh, ste : (n_meshes, n_t)
        Mesh stiffness k_j(t) (N/m) and transmission error delta_j(t) (m) at each time step.
    dt_s : float
        Time step, s.
    obs : (n_obs, n_modes)
        Observation shapes: the response at observation i is obs[i] . q.
    residual_compliance : (n_meshes, n_meshes), optional
        Static mesh compliance C_res of the modes above the basis (m/N, residual flexibility,
        "static correction"): the modes left out respond quasi-statically to the mesh forces,
        ``e = r q + C_res f``. The same term the simulation adds to its mesh transfer
        (``gearwhine.simulate.runup.residual_compliance_of``, ``docs/modal.md``); it carries
        most of the sun meshes' static compliance, so without it the low-speed DTE is a few
        per cent of the STE instead of the STE. The observation responses are those of the
        kept modes (the residual adds deflection, not housing acceleration), as in the solver.

    Returns
    -------
    dte : (n_meshes, n_t)
        Dynamic transmission errors e_j(t), m.
    acc_obs : (n_obs, n_t)
        Accelerations at the observation points, m/s^2 (from the equation of motion, so no
        numerical differentiation).

    Notes
    -----
    Each step solves the 2N x 2N system (I + S diag(g_{n+1})) e_{n+1} = r z + S p_{n+1} with
    S = r diag(M1_q) r^T + C_res, which makes the stiffness fluctuation (and the residual's
    instantaneous coupling) implicit (no step restriction from it); p = k delta, z the free
    response of the modes over the step. Starts from the quasi-static state at rest (still
    discard a short settling interval: the dynamic part of the response builds up over a few
    time constants).
    """
    d = discretise_modes(omega_rad_s, zeta, dt_s)
    r = np.ascontiguousarray(r, dtype=np.float64)
    rt = np.ascontiguousarray(r.T)
    n_m, n_t = r.shape[1], k_mesh.shape[1]
    g = k_mesh - k_mesh.mean(axis=1, keepdims=True)
    p = k_mesh * ste
    s_mat = (r * d["mq1"]) @ r.T
    m = r.shape[0]
    c_res = np.zeros((m, m))
    if residual_compliance is not None:
        c_res = np.asarray(residual_compliance, dtype=np.float64)
        if c_res.shape != (m, m) or not np.all(np.isfinite(c_res)):
            raise ValueError(f"residual_compliance has shape {c_res.shape}, expected finite "
                             f"({m}, {m})")
        s_mat = s_mat + c_res
    eye = np.eye(m)
    two_zw = 2.0 * np.asarray(zeta) * np.asarray(omega_rad_s)
    w2 = np.asarray(omega_rad_s, dtype=np.float64) ** 2
    p11, p12, p21, p22 = d["p11"], d["p12"], d["p21"], d["p22"]
    aq, av = d["mq0"] - d["mq1"], d["mv0"] - d["mv1"]
    mq1, mv1 = d["mq1"], d["mv1"]
    # start from the quasi-static state of the first instant (no load step, no start-up
    # transient): e = C f, f = p_0 - g_0 e with C = r Omega^-2 r^T + C_res, at rest
    c_tot = (r / w2) @ rt + c_res
    e = np.linalg.solve(eye + c_tot * g[:, 0], c_tot @ p[:, 0])
    u = rt @ (p[:, 0] - g[:, 0] * e)
    q = u / w2
    v = np.zeros(n_m)
    dte = np.empty((r.shape[0], n_t))
    acc = np.empty((obs.shape[0], n_t))
    dte[:, 0] = e
    acc[:, 0] = obs @ (u - np.asarray(omega_rad_s) ** 2 * q)
    step = max(n_t // 50, 1)
    solve = np.linalg.solve
    for n in range(1, n_t):
        zq = p11 * q + p12 * v + aq * u
        zv = p21 * q + p22 * v + av * u
        gn = g[:, n]
        pn = p[:, n]
        e = solve(eye + s_mat * gn, r @ zq + s_mat @ pn)
        u = rt @ (pn - gn * e)
        q = zq + mq1 * u
        v = zv + mv1 * u
        dte[:, n] = e
        acc[:, n] = obs @ (u - two_zw * v - w2 * q)
        if progress is not None and n % step == 0:
            progress(n, n_t)
    return dte, acc


# --------------------------------------------------------------------------------------------
# planets passing the sensors: moving loads on the fixed housing
# --------------------------------------------------------------------------------------------
def oscillator_filters(omega_rad_s: NDArray[np.float64], zeta: NDArray[np.float64],
                       dt_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """IIR filters (b, a), (n_modes, 3) each: modal input u -> modal acceleration q''.

    The exact first-order-hold step of :func:`discretise_modes`,
    ``x_{n+1} = Phi x_n + M0 u_n + M1 (u_{n+1} - u_n)`` (x = (q, q')), with the output
    ``q''_n = u_n - 2 zeta omega q'_n - omega^2 q_n`` (the equation of motion, no numerical
    differentiation), written as a state-space system in xi_n = x_n - M1 u_n
    (``xi_{n+1} = Phi xi_n + (Phi M1 + M0 - M1) u_n``) and converted to a transfer function,
    so that ``scipy.signal.lfilter`` runs the recursion. Rigid-body modes (omega = 0) get
    b = 0.
    """
    d = discretise_modes(omega_rad_s, zeta, dt_s)
    w = np.asarray(omega_rad_s, dtype=np.float64)
    z = np.asarray(zeta, dtype=np.float64)
    b_all = np.zeros((w.size, 3))
    a_all = np.zeros((w.size, 3))
    for m in range(w.size):
        phi = np.array([[d["p11"][m], d["p12"][m]], [d["p21"][m], d["p22"][m]]])
        g1 = np.array([d["mq1"][m], d["mv1"][m]])
        g0 = np.array([d["mq0"][m], d["mv0"][m]]) - g1
        c = np.array([-(w[m] ** 2), -2.0 * z[m] * w[m]])
        num, den = signal.ss2tf(phi, (phi @ g1 + g0)[:, None], c[None, :],
                                np.array([[c @ g1 + 1.0]]))
        a_all[m] = den
        b_all[m] = num[0] if w[m] > 0 else 0.0
    return b_all, a_all


def second_derivative(x: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """d^2x/dt^2 along the last axis: 8th-order central differences (9 points).

    Relative error of the stencil on a sine: 6e-6 at 10 kHz, 4e-5 at 12.8 kHz for
    dt = 1/102400 s (the bench's integration step); second-order one-sided at the 4 end
    samples of each side (the start is discarded with the settling interval).
    """
    x = np.asarray(x, dtype=np.float64)
    c = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315,
                  -1 / 560])
    out = np.empty_like(x)
    n = x.shape[-1]
    if n < 9:
        raise ValueError(f"second_derivative needs >= 9 samples, got {n}")
    inner = sum(c[i] * x[..., i : n - 8 + i] for i in range(9))
    out[..., 4 : n - 4] = inner
    for i in (*range(4), *range(n - 4, n)):
        j = min(max(i, 1), n - 2)
        out[..., i] = x[..., j - 1] - 2.0 * x[..., j] + x[..., j + 1]
    return out / dt_s**2


def periodic_spline(angles_rad: NDArray[np.float64], values: NDArray[np.float64]):
    """Periodic cubic spline through samples round a circle (angles along axis 0).

    Returns a callable ``f(theta)`` -> values at any angles (rad, any range), shape
    ``theta.shape + values.shape[1:]``.
    """
    from scipy.interpolate import CubicSpline

    th = np.mod(np.asarray(angles_rad, dtype=np.float64), 2 * np.pi)
    order = np.argsort(th)
    th = th[order]
    v = np.asarray(values, dtype=np.float64)[order]
    if np.any(np.diff(th) <= 0):
        raise ValueError("periodic_spline: the angles must be distinct (mod 2 pi)")
    spl = CubicSpline(np.r_[th, th[0] + 2 * np.pi], np.concatenate([v, v[:1]]),
                      bc_type="periodic", axis=0)
    start = th[0]

    def f(theta):
        return spl(start + np.mod(np.asarray(theta, dtype=np.float64) - start, 2 * np.pi))

    return f


def sensor_influence_rings(basis, sensor, keep: NDArray[np.bool_], *,
                           residual_factor: float = 1.0) -> dict:
    """How a planet's mesh inputs at any ring angle reach one sensor, from the modal basis.

    The coupled basis is computed in the carrier frame with the planets at ``psi_n``; its
    transfer rings hold the mode shapes phi_k at every outer-surface node of the sensor's
    axial level, in the sensor's local direction (``metadata["transfer_rings"]``). On the
    axisymmetric housing (``support = "flange"``) a load of planet 0's mesh j0 reaches the
    ring node at carrier angle phi exactly as the same load, turned to the ring angle
    ``theta = psi_0 + theta_s - phi``, reaches the sensor at theta_s. So mode k's influence of
    a mesh input at ring angle theta on the sensor is ``phi_k(psi_0 + theta_s - theta) r_j0k``
    (shape at the sensor times participation at the load point), sampled at the ring nodes'
    thetas. The modes above the basis add the static residual
    ``o^T K^+ R_j0 - sum_k phi_k r_j0k / omega_k^2`` (all flexible design modes), scaled by
    ``1 / residual_factor^2`` for the as-built structure.

    Parameters
    ----------
    basis : ModalBasis
        Built with the sensor (``build_modal_basis(..., sensors=[...])``).
    sensor : (name, angle_deg, axial_position_m or None, direction)
    keep : (n_modes,) bool
        The modes the bench integrates (rigid-body modes dropped).

    Returns
    -------
    dict
        ``theta`` (M,) load ring angles (rad, fixed frame), ``dyn`` {"sun_mesh",
        "ring_mesh": (M, n_keep)} (1/kg), ``res`` {path: (M,)} (m/N).
    """
    from gearwhine.simulate.modal import TRANSFER_PREFIX, _local_direction

    name, ang_deg, z, direction = sensor
    meta = dict(basis.metadata)
    if meta.get("housing_support") not in (None, "flange"):
        raise ValueError(f"the virtual bench's moving loads need the axisymmetric housing "
                         f"(support = 'flange'), the basis has {meta.get('housing_support')!r}")
    rings = list(meta.get("transfer_rings", []) or [])
    if not rings:
        raise ValueError("the modal basis has no transfer rings: build it with "
                         "gearwhine.simulate.modal.build_modal_basis(..., sensors=[...])")
    zz = float(rings[0]["axial_position_m"]) if z is None else float(z)
    local = _local_direction(direction or "radial", np.deg2rad(ang_deg))
    idx = [i for i, rg in enumerate(rings)
           if abs(float(rg["axial_position_m"]) - zz) < 1e-9
           and np.allclose(rg["direction_local"], local, atol=1e-9)]
    if not idx:
        raise ValueError(f"sensor {name!r}: the basis has no transfer ring at {zz} m, "
                         f"local direction {local}")
    pre = f"{TRANSFER_PREFIX}{idx[0]}@"
    names = list(basis.obs_names)
    rows = [j for j, s in enumerate(names) if s.startswith(pre)]
    phi_c = np.deg2rad([float(names[j][len(pre):]) for j in rows])
    u = np.asarray(basis.obs_shapes, dtype=np.float64)[rows]  # (M, K)
    r = np.asarray(basis.r, dtype=np.float64)
    w = np.asarray(basis.omega_rad_s, dtype=np.float64)
    flex = w > 0
    comp = getattr(basis, "obs_mesh_compliance_m_per_n", None)
    n = basis.n_planets
    psi0 = float(basis.planet_angles_rad[0])
    out = {"theta": psi0 + np.deg2rad(ang_deg) - phi_c, "dyn": {}, "res": {}}
    for path, j0 in (("sun_mesh", 0), ("ring_mesh", n)):
        out["dyn"][path] = (u * r[j0][None, :])[:, keep]
        if comp is None:
            out["res"][path] = np.zeros(len(rows))
        else:
            res = (np.asarray(comp, dtype=np.float64)[rows, j0]
                   - (u[:, flex] * (r[j0, flex] / w[flex] ** 2)).sum(axis=1))
            out["res"][path] = res / residual_factor**2
    return out


def moving_load_acceleration(
    omega_rad_s: NDArray[np.float64], zeta: NDArray[np.float64], influence: dict,
    inputs: dict, planet_angles_rad: NDArray[np.float64],
    carrier_angle_rad: NDArray[np.float64], dt_s: float, *, chunk: int = 1 << 16,
) -> NDArray[np.float64]:
    """Acceleration of a fixed sensor under the planets' moving mesh loads, m/s^2, (n_t,).

    ``a(t) = sum_k q_k''(t) + d^2/dt^2 [sum_n sum_path res(theta_n(t)) f_n(t)]`` with
    ``q_k'' + 2 zeta_k omega_k q_k' + omega_k^2 q_k = sum_n sum_path W_k(theta_n(t)) f_n(t)``,
    ``theta_n(t) = psi_n + theta_c(t)`` each planet's ring angle at each sample and W_k, res
    the influences of :func:`sensor_influence_rings` interpolated there (periodic cubic
    splines). The oscillators are the exact first-order-hold recursion
    (:func:`oscillator_filters`), run in chunks of samples with their state carried over,
    started at rest in the quasi-static state of the first sample.

    Parameters
    ----------
    omega_rad_s, zeta : (K,)
    influence : dict
        ``theta`` (M,), ``dyn`` {path: (M, K)}, ``res`` {path: (M,)}.
    inputs : dict
        {path: (N, n_t)}: each planet's input on that path (N, the equivalent mesh excitation).
    planet_angles_rad : (N,)
    carrier_angle_rad : (n_t,)
    dt_s : float
    """
    th_c = np.asarray(carrier_angle_rad, dtype=np.float64)
    psi = np.asarray(planet_angles_rad, dtype=np.float64)
    n_t = th_c.size
    b_f, a_f = oscillator_filters(omega_rad_s, zeta, dt_s)
    paths = list(influence["dyn"])
    dyn = {p: periodic_spline(influence["theta"], influence["dyn"][p]) for p in paths}
    res = {p: periodic_spline(influence["theta"], influence["res"][p]) for p in paths}
    k_modes = b_f.shape[0]
    state = None
    acc = np.zeros(n_t)  # the oscillators' state part, sum_k (q_k'' - u_k)
    direct = np.zeros(n_t)  # the modal forces' direct part, sum_k u_k
    static = np.zeros(n_t)
    for i0 in range(0, n_t, chunk):
        sl = slice(i0, min(n_t, i0 + chunk))
        u = np.zeros((sl.stop - sl.start, k_modes))
        for n in range(psi.size):
            th = psi[n] + th_c[sl]
            for p in paths:
                f = np.asarray(inputs[p][n][sl], dtype=np.float64)
                u += dyn[p](th) * f[:, None]
                static[sl] += res[p](th) * f
        if state is None:
            # quasi-static start: each filter's steady state for a constant input u[0]
            state = np.stack([signal.lfilter_zi(b_f[m], a_f[m]) * u[0, m]
                              for m in range(k_modes)])
        for m in range(k_modes):
            y, state[m] = signal.lfilter(b_f[m], a_f[m], u[:, m], zi=state[m])
            acc[sl] += y
        direct[sl] = u.sum(axis=1)
    # q'' = u - 2 zeta omega q' - omega^2 q: the direct part u is exact at the samples; the
    # state part saw the first-order hold's interpolated input, which the equaliser undoes
    return direct + foh_equalise(acc - direct) + second_derivative(static, dt_s)


def foh_equalise(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Undo the first-order hold's input interpolation: 3-tap FIR [-1/12, 7/6, -1/12].

    Along the last axis.

    The exact-FOH oscillators see their input linearly interpolated between samples, a
    triangle filter of response sinc^2(f dt) = 1 - (2 pi f dt)^2 / 12 + ... (2.3 % low at
    8.6 kHz for dt = 1/102400 s). The 3-tap filter's response 1 + (1 - cos(2 pi f dt)) / 6
    undoes it to 8e-4 at 8.6 kHz and 4e-3 at 12.8 kHz (the measured band's top). Applied to
    the oscillators' state response (``q'' - u``: the direct part u of the acceleration is
    exact at the samples; the chain is linear and time-invariant in the fixed frame); the
    first and last sample are left as they are.
    """
    x = np.asarray(x, dtype=np.float64)
    out = x.copy()
    out[..., 1:-1] = (7.0 / 6.0) * x[..., 1:-1] - (x[..., :-2] + x[..., 2:]) / 12.0
    return out


def campaign_sensors(manifest_file: Path | None = None) -> list[tuple]:
    """The accelerometers of campaign.toml: (name, angle_deg, axial_position_m, direction).

    The same description the simulation reads from the imported campaign (``gearwhine
    demo``); every run of this campaign has the same sensors (its ``[defaults.channels]``).
    """
    from gearwhine.io.campaign import load_manifest

    man = load_manifest(manifest_file or HERE / "campaign.toml")
    out: list[tuple] = []
    for run in man.runs:
        specs = [(c.name, float(c.angle_deg or 0.0), c.axial_position_m, c.direction or "radial")
                 for c in sorted(run.channels, key=lambda c: c.source)
                 if c.quantity == "acceleration"]
        if out and specs != out:
            raise ValueError(f"run {run.name!r} has other sensors than the first run")
        out = specs
    if not out:
        raise ValueError("campaign.toml describes no accelerometer")
    return out


def tacho_waveform(
    shaft_angle: NDArray[np.float64], fs_hz: float, *, pulses_per_rev: int, rng,
    jitter_s: float, high_v: float = 5.0, duty: float = 0.1, noise_v: float = 0.02,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A pulse tacho on a shaft: 0/``high_v`` pulses with anti-aliased edges, jitter and noise.

    The pulse k starts when the shaft angle crosses ``2 pi k / ppr`` (found by interpolation),
    moved by Gaussian edge jitter of ``jitter_s`` rms; each pulse lasts ``duty`` of a pulse
    period at the local speed. Returns the waveform (V) and the true (unjittered) pulse times.
    """
    n = shaft_angle.size
    t = np.arange(n) / fs_hz
    pulses = shaft_angle * pulses_per_rev / (2 * np.pi)
    k = np.arange(np.ceil(pulses[0] + 1e-12), np.floor(pulses[-1]) + 1)
    t_true = np.interp(k, pulses, t)
    # pulse period at the local speed (the last pulse reuses the one before)
    period = np.diff(t_true, append=t_true[-1] + (t_true[-1] - t_true[-2]))
    t_on = t_true + rng.normal(0.0, jitter_s, k.size)
    t_off = t_on + duty * period
    # level = fraction of each sample interval spent high (box-filtered edges)
    cum = np.zeros(n + 1)
    for a, b in ((t_on, 1.0), (t_off, -1.0)):
        pos = a * fs_hz
        i = np.floor(pos).astype(int)
        frac = pos - i
        ok = (i >= 0) & (i < n)
        np.add.at(cum, i[ok], b * (1.0 - frac[ok]))
        np.add.at(cum, i[ok] + 1, b * frac[ok])
    level = np.cumsum(cum)[:n]
    wave = high_v * np.clip(level, 0.0, 1.0) + rng.normal(0.0, noise_v, n)
    return wave, t_true


def decimate_by(x: NDArray[np.float64], factor: int) -> NDArray[np.float64]:
    """Anti-aliased decimation (zero-phase FIR, scipy.signal.decimate) along the last axis."""
    if factor == 1:
        return x
    return signal.decimate(x, factor, ftype="fir", n=64 * factor + 1, zero_phase=True, axis=-1)


# --------------------------------------------------------------------------------------------
# the bench
# --------------------------------------------------------------------------------------------
HERE = Path(__file__).resolve().parent

#: The hidden "as-built" truth of the virtual bench (written to truth.json). Units in the names.
TRUTH = {
    "seed": 20190853,
    # tangential pin-position errors, um (through H2's multi-mesh contact: load sharing about
    # 0.31 / 0.49 / 0.20 at 50 N*m, 0.32 / 0.41 / 0.27 at 100 N*m). Sub-micron because the
    # contact model locates the sun and the carrier rigidly: no floating member equalises the
    # load, so a few um would unload a planet completely at these torques.
    "planet_position_error_um": [0.0, 0.4, -0.25],
    # planet tooth run-out (eccentricity), um, added in time as a once-per-planet-revolution
    # transmission error on both meshes of the planet (of the order of the mean mesh
    # deflection, 0.7-1.4 um, so the linear model stays in contact)
    "planet_runout_um": [0.15, 0.3, 0.1],
    "planet_runout_phase_deg": [0.0, 140.0, 250.0],
    # the as-built structure: natural frequencies of housing modes 2 % below the design model
    # (mounting on the bench), other modes 1 % below; damping 1.25 x the design model's
    "housing_frequency_factor": 0.98,
    "gear_frequency_factor": 0.99,
    # the coupled basis keeps every mode below 15 kHz (1.5 x the 10 kHz band, the
    # simulation's rule: gearwhine.simulate.runup.basis_fmax_hz; 14 and 18 kHz bases give Lw
    # within 0.3 dB); the modes above it enter through their static mesh compliance (residual
    # flexibility, as in the simulation); as built they are 1 % lower too
    "modal_basis_fmax_hz": 15000.0,
    "residual_frequency_factor": 0.99,
    "damping_factor": 1.25,
    # the housing path: planets' mesh inputs as moving loads on the fixed housing, through
    # the as-built modes (moving_load_acceleration); the sensors are campaign.toml's
    "housing_path": "moving loads at the planets' instantaneous ring angles, as-built modes "
                    "of the coupled basis' transfer rings (periodic cubic splines) plus the "
                    "static residual of the modes above the basis",
    # the excitation tables: sun positions per mesh period doubled from 256 until the STE
    # harmonics 1..128 are converged to 2 % (compute_excitation's "auto" sampling)
    "excitation_harmonics_converged": 128,
    # acquisition
    "integration_rate_hz": 102400.0,
    "sample_rate_hz": 25600.0,
    # excitation band: every mesh harmonic below 16 kHz, a raised-cosine taper to 24 kHz
    # (the measured band ends at 12.8 kHz; the integration's Nyquist is 51.2 kHz)
    "excitation_pass_hz": 16000.0,
    "excitation_stop_hz": 24000.0,
    "accelerometer_noise_m_s2_rms": 0.02,
    "accelerometer_sensitivity_v_per_m_s2": 0.0102,
    "adc_full_scale_v": 10.0,
    "tacho_jitter_s": 5e-6,
    "tacho_pulses_per_rev": 1,
    "settle_s": 0.4,
    "ramp": {"rpm_start": 300.0, "rpm_end": 3000.0, "duration_s": 20.0, "ripple_rpm": 6.0,
             "ripple_hz": 1.3, "hold_s": 1.0},
    "torques_nm": [50.0, 100.0],
}


#: What each as-built difference is (written to truth.json beside the values): the differences
#: from the design model the simulation uses, which are what the demo's scores measure.
TRUTH_NOTES = {
    "physics": "The same physics as gearwhine's chain (extended, body-coupled contact of "
               "compute_excitation; the coupled gear set + drivetrain + FE housing basis of "
               "build_modal_basis with the campaign's sensors; the fixed-frame housing path), "
               "computed independently: eq. 25 integrated in time along the ramp, then the "
               "planets' mesh inputs as moving loads at their instantaneous ring angles "
               "through the housing modes at the load point and at each sensor.",
    "planet_position_error_um": "tangential pin-position errors of planets 0, 1, 2 (through "
                                "the multi-mesh contact: unequal load sharing, see runs.*."
                                "load_sharing; the source of the sidebands at carrier orders "
                                "the perfect set cancels)",
    "planet_runout_um": "planet tooth run-out, a once-per-planet-revolution transmission error "
                        "on both meshes of each planet (lines at the planets' spin orders)",
    "housing_frequency_factor": "as-built natural frequencies of the housing modes / design",
    "gear_frequency_factor": "as-built natural frequencies of the other modes / design",
    "residual_frequency_factor": "the modes above the 15 kHz basis (static residual of the "
                                 "meshes and of the sensors' transfer) as built: compliance "
                                 "/ factor^2",
    "damping_factor": "as-built modal damping ratios / design (0.02)",
    "housing_path": "how the sensors see the planets (no planet-to-sensor window weights)",
    "sensors": "runs.*.sensors: name, angle_deg, axial_position_m (null: the ring's axial "
               "centre), direction, read from campaign.toml",
    "acquisition": "accelerometer_noise_m_s2_rms (white, before the ADC), 16-bit ADC with a "
                   "per-channel range of 25 % headroom (runs.*.adc_range_v), tacho edge "
                   "jitter tacho_jitter_s rms, speed ramp with ripple (ramp)",
}


def _as_built_gearset(gs, truth):
    """The bundled (design) gear set with the bench's pin-position errors."""
    import dataclasses

    from gearwhine.simulate.gearset import PlanetErrors

    n = gs.n_planets
    errs = PlanetErrors.zeros(n)
    errs = dataclasses.replace(errs, planet_position_error_m=tuple(
        1e-6 * v for v in truth["planet_position_error_um"]))
    return dataclasses.replace(gs, errors=errs)


def simulate_run(torque_nm: float, truth=TRUTH, *, duration_s: float | None = None,
                 progress=None, excitation=None, basis=None, sensors=None) -> dict:
    """One run-up of the virtual bench at an output torque: returns the channels (float64).

    ``excitation`` and ``basis`` replace H2's ``compute_excitation`` and H3's
    ``build_modal_basis`` results (tests use small stand-ins; a stand-in basis needs transfer
    rings for the sensors). ``sensors`` (name, angle_deg, axial_m, direction) default to
    campaign.toml's (:func:`campaign_sensors`).
    """
    from gearwhine.simulate.gearset import bundled_gearset_path, load_gearset
    from gearwhine.simulate.geometry import compute_geometry

    sensors = campaign_sensors() if sensors is None else list(sensors)
    gs_design = load_gearset(bundled_gearset_path("neufond2019"))
    gs = _as_built_gearset(gs_design, truth)
    n = gs.n_planets
    zs, zp, zr = gs.sun.teeth, gs.planet.teeth, gs.ring.teeth
    if excitation is None:
        from gearwhine.simulate.excitation import compute_excitation

        excitation = compute_excitation(
            gs, torque_nm=torque_nm, n_positions="auto",
            n_harmonics_converged=truth["excitation_harmonics_converged"])
    exc = excitation
    if basis is None:
        from gearwhine.simulate.modal import build_modal_basis

        basis = build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                                  model="full", fmax_hz=truth["modal_basis_fmax_hz"],
                                  sensors=sensors)
    # as-built structure: frequency and damping factors (the design model is the simulation's)
    keep = np.asarray(basis.freq_hz) > 5.0  # rigid-body modes carry no mesh deflection
    kinds = np.asarray(basis.mode_type)[keep]
    fac = np.where(kinds == "housing", truth["housing_frequency_factor"],
                   truth["gear_frequency_factor"])
    omega = np.asarray(basis.omega_rad_s)[keep] * fac
    zeta = np.asarray(basis.zeta)[keep] * truth["damping_factor"]
    r = np.asarray(basis.r)[:, keep]

    fs_int = truth["integration_rate_hz"]
    dec = int(round(fs_int / truth["sample_rate_hz"]))
    ramp = dict(truth["ramp"])
    if duration_s is not None:
        ramp["duration_s"] = duration_s
    t_total = truth["settle_s"] + ramp["duration_s"]
    nt = int(round(t_total * fs_int))
    t = np.arange(nt) / fs_int - truth["settle_s"]
    rpm = speed_ramp_rpm(np.maximum(t, 0.0), rpm_start=ramp["rpm_start"],
                         rpm_end=ramp["rpm_end"], duration_s=ramp["duration_s"],
                         ripple_rpm=ramp["ripple_rpm"], ripple_hz=ramp["ripple_hz"],
                         settle_s=ramp["hold_s"])
    th_sun = shaft_angle_rad(rpm, 1.0 / fs_int)
    th_c = th_sun * zs / (zs + zr)
    mesh_cycles = zr * th_c / (2 * np.pi)

    # excitation tables over one mesh period -> band-limited, at the instantaneous mesh phase
    f_mesh = zr * np.gradient(th_c, 1.0 / fs_int) / (2 * np.pi)
    band = {"mesh_frequency_hz": f_mesh, "f_pass_hz": truth["excitation_pass_hz"],
            "f_stop_hz": truth["excitation_stop_hz"]}
    n_pos = np.asarray(exc.ste_m).shape[1]
    k_t = eval_fourier_table(fourier_table(exc.k_mesh_n_per_m, n_pos // 2 - 1), mesh_cycles,
                             **band)
    d_t = eval_fourier_table(fourier_table(exc.ste_m, n_pos // 2 - 1), mesh_cycles, **band)
    # planet run-out: planet spin relative to the carrier is -(Zr/Zp) theta_c; the eccentricity
    # projects on the sun-side and ring-side lines of action (directions pi/2 -+ alpha from the
    # planet's outward radial axis; operating pressure angles from the geometry)
    geo = compute_geometry(gs)
    a_s, a_r = _pressure_angles(geo)
    th_p = -(zr / zp) * th_c
    for i in range(n):
        e = 1e-6 * truth["planet_runout_um"][i]
        ph = np.deg2rad(truth["planet_runout_phase_deg"][i])
        d_t[i] += e * np.cos(th_p + ph - (np.pi / 2 - a_s))
        d_t[n + i] += e * np.cos(th_p + ph - (np.pi / 2 + a_r))
    c_res = residual_mesh_compliance(basis, truth)
    # the gear set in the carrier frame (eq. 25 in time); no observation there: the housing
    # answers the mesh inputs in the fixed frame below
    dte, _ = integrate_modal(omega, zeta, r, k_t, d_t, 1.0 / fs_int, np.zeros((0, r.shape[1])),
                             residual_compliance=c_res, progress=progress)
    # the equivalent mesh excitation f_j = k_j delta_j - g_j e_j: what drives the modes (r^T f)
    f_exc = k_t * d_t - (k_t - k_t.mean(axis=1, keepdims=True)) * dte
    del k_t, d_t
    inputs = {"sun_mesh": f_exc[:n], "ring_mesh": f_exc[n:]}
    planet_angles = np.asarray(gs.planet_angles_rad)
    rng = np.random.default_rng([truth["seed"], int(round(torque_nm))])
    out = {"sensor_names": [s_[0] for s_ in sensors]}
    start = int(round(truth["settle_s"] * fs_int))
    for sensor in sensors:
        infl = sensor_influence_rings(basis, sensor, keep,
                                      residual_factor=truth["residual_frequency_factor"])
        a = moving_load_acceleration(omega, zeta, infl, inputs, planet_angles, th_c,
                                     1.0 / fs_int)[start:]
        out[sensor[0]] = decimate_by(a, dec) + rng.normal(
            0.0, truth["accelerometer_noise_m_s2_rms"], (a.size + dec - 1) // dec)
    th_out = th_sun[start:] - th_sun[start]
    tacho, _ = tacho_waveform(th_out[::dec], truth["sample_rate_hz"],
                              pulses_per_rev=truth["tacho_pulses_per_rev"], rng=rng,
                              jitter_s=truth["tacho_jitter_s"])
    out["tacho"] = tacho
    out["rpm_true"] = rpm[start::dec]
    out["sensors"] = [list(s_) for s_ in sensors]
    out["dte_rms_m"] = np.sqrt(np.mean((dte - dte.mean(axis=1, keepdims=True)) ** 2, axis=1))
    out["design_freq_hz"] = np.asarray(basis.freq_hz)[keep]
    out["as_built_freq_hz"] = omega / (2 * np.pi)
    out["load_sharing"] = np.asarray(getattr(exc, "load_sharing", np.full(n, 1.0 / n)))
    out["excitation_positions"] = int(n_pos)
    return out


def residual_mesh_compliance(basis, truth=TRUTH) -> NDArray[np.float64] | None:
    """Static mesh compliance of the as-built modes above the basis, (2N, 2N) m/N, or None.

    ``basis.mesh_compliance_m_per_n`` is the design model's total static mesh compliance
    C = R^T K^+ R (flexible part, ``docs/modal.md``); the modes above f_max hold
    C - sum_kept r_k r_k^T / omega_k^2 of it (computed here from the *design* kept modes, so the
    residual is the design model's, as the simulation's ``residual_compliance_of``). The
    as-built structure has its modes above f_max lowered like the other non-housing modes
    (they are gear-set modes: the sun-dominated 12 and 17 kHz families), i.e. their
    compliance raised by ``1 / residual_frequency_factor^2``. None when the basis does not
    carry the total (external bases without it; small test stand-ins).
    """
    total = getattr(basis, "mesh_compliance_m_per_n", None)
    if total is None:
        return None
    w = np.asarray(basis.omega_rad_s, dtype=np.float64)
    r = np.asarray(basis.r, dtype=np.float64)
    flex = w > 0
    res = np.asarray(total, dtype=np.float64) - (r[:, flex] / w[flex] ** 2) @ r[:, flex].T
    res = 0.5 * (res + res.T)
    return res / truth.get("residual_frequency_factor", 1.0) ** 2


def _pressure_angles(geo) -> tuple[float, float]:
    """Operating pressure angles (sun-planet, planet-ring), rad, from H2's Geometry."""
    a_s, a_r = geo.operating_pressure_angles_rad
    return float(a_s), float(a_r)


# --------------------------------------------------------------------------------------------
# acquisition and files
# --------------------------------------------------------------------------------------------
_RANGES_V = (0.5, 1.0, 2.0, 5.0, 10.0)


def adc_codes(volts: NDArray[np.float64], full_scale_v: float) -> NDArray[np.int16]:
    """16-bit ADC: round to codes of full_scale / 32767 V, saturating at the range."""
    lsb = full_scale_v / 32767.0
    return np.clip(np.round(volts / lsb), -32767, 32767).astype(np.int16)


def choose_range_v(peak_v: float) -> float:
    """The smallest input range of the (virtual) DAQ with 25 % headroom over the peak."""
    for r in _RANGES_V:
        if 1.25 * peak_v <= r:
            return r
    return _RANGES_V[-1]


def make_recording(torque_nm: float, truth=TRUTH, *, duration_s: float | None = None,
                   progress=None, **overrides):
    """One run as a RawRecording of DAQ voltages (ai0, ai1 accelerometers; ai2 tacho)."""
    from gearwhine.io._raw import RawChannel, RawRecording

    run = simulate_run(torque_nm, truth, duration_s=duration_s, progress=progress, **overrides)
    sens = truth["accelerometer_sensitivity_v_per_m_s2"]
    chans = []
    ranges = {}
    for i, name in enumerate(run["sensor_names"]):
        volts = run[name] * sens
        fs_v = choose_range_v(float(np.abs(volts).max()))
        ranges[name] = fs_v
        chans.append(RawChannel(name=f"ai{i}", raw=adc_codes(volts, fs_v), unit="V",
                                quantity="voltage", scale=fs_v / 32767.0,
                                full_scale=(-32767.0, 32767.0)))
    tacho_fs = 10.0
    chans.append(RawChannel(name=f"ai{len(run['sensor_names'])}",
                            raw=adc_codes(run["tacho"], tacho_fs), unit="V", quantity="voltage",
                            scale=tacho_fs / 32767.0, full_scale=(-32767.0, 32767.0)))
    meta = {
        "synthetic": True,
        "generator": "campaigns/neufond2019-virtual-bench/make_virtual_bench.py",
        "output_torque_nm": float(torque_nm),
        "adc_range_v": ranges,
        "statement": "Synthetic virtual-bench run, not a measurement.",
    }
    rec = RawRecording(sample_rate_hz=truth["sample_rate_hz"], channels=tuple(chans),
                       source=f"virtual bench {torque_nm:g} N*m", metadata=meta)
    return rec, run


def main(argv=None) -> int:
    import argparse
    import json
    import time

    from gearwhine.io.hdf5 import write_recording_hdf5

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=None, help="output folder (default: beside the script; "
                    "with --quick: ./virtual-bench-quick, never the campaign's own files)")
    ap.add_argument("--quick", action="store_true", help="3 s ramps, for a smoke test")
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = str(Path.cwd() / "virtual-bench-quick") if args.quick else str(HERE)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    for torque in TRUTH["torques_nm"]:
        t0 = time.perf_counter()

        def progress(done, total, torque=torque, t0=t0):
            if done % (total // 10 or 1) < total // 50 + 1:
                print(f"  {torque:g} N*m: {100 * done / total:3.0f}% "
                      f"({time.perf_counter() - t0:.0f} s)", flush=True)

        rec, run = make_recording(torque, duration_s=3.0 if args.quick else None,
                                  progress=progress)
        path = out / f"runup_{int(round(torque)):03d}Nm.h5"
        write_recording_hdf5(path, rec, compression="gzip")
        summary[f"{torque:g}"] = {
            "file": path.name, "seconds": round(time.perf_counter() - t0, 1),
            "acc_rms_m_s2": {k: float(np.sqrt(np.mean(run[k] ** 2)))
                             for k in run["sensor_names"]},
            "sensors": run["sensors"],
            "excitation_positions_per_mesh_period": run["excitation_positions"],
            "dte_rms_um": [round(1e6 * float(v), 4) for v in run["dte_rms_m"]],
            "adc_range_v": rec.metadata["adc_range_v"],
            "load_sharing": [round(float(v), 4) for v in run["load_sharing"]],
            "design_freq_hz": [round(float(v), 1) for v in run["design_freq_hz"]],
            "as_built_freq_hz": [round(float(v), 1) for v in run["as_built_freq_hz"]],
        }
        print(f"{path.name}: {path.stat().st_size / 1e6:.2f} MB, "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
    (out / "truth.json").write_text(json.dumps({"statement": "SYNTHETIC: the as-built "
                                                "parameters of the virtual bench",
                                                "notes": TRUTH_NOTES, **TRUTH,
                                                "runs": summary}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
