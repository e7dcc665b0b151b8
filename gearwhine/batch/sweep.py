"""One design variant through the whole chain, and a sweep of them (local or on Dask).

:func:`compute_variant` is what a worker runs: the base gear set with the variant's values ->
excitation (STE, mesh stiffness, load sharing; eq. 9-19) -> modal basis (eq. 20-22; the
variant's own, or the shared one) -> iterative spectral run-up (eq. 24-29) -> sound power
(eq. 33-36) -> the row's metrics. It imports numpy / scipy / gearwhine.simulate only.

Metrics of a row (over the converged, stable speeds of the grid):

``lw_mean_db``          power average of the sound power level, :math:`10\\log_{10}
                        \\overline{10^{L_w/10}}`, dB re 1e-12 W
``lw_max_db``           largest :math:`L_w`, dB re 1e-12 W
``dte_max_um``          largest peak-to-peak dynamic transmission error over the meshes and
                        speeds (max - min over one mesh period), um
``critical_speed_rpm``  input speed of ``dte_max_um``
``dte_rms_max_um``      largest rms of the fluctuating DTE, um
``ste_pp_max_um``       largest peak-to-peak loaded STE over the meshes (quasi-static), um
``load_sharing_factor`` ISO K_gamma: N x the largest planet's share of the load
``n_unconverged``, ``n_unstable``, ``n_modes``
``n_unloaded_planets``  planets whose errors exceed the mesh deflection at the variant's torque:
                        modelled without mesh springs (as ``gearwhine simulate`` does), each
                        named with its clearance in ``notes``

When the housing moves at rounding level (the lumped model's rigid ring under in-phase
planets radiates nothing, see :func:`gearwhine.simulate.runup.housing_relative_level`), the
``lw_*`` metrics are NaN and ``notes`` says why: never a rounding-noise number.

A variant that fails (a value the gear set rejects, an interference, a contact that does not
converge, no stable speed) returns ``status = "error"`` with the message: the sweep goes on.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gearwhine.batch.spec import SweepSpec, Variant, expand_variants, variant_gearset_dict
from gearwhine.errors import GearwhineInputError

__all__ = [
    "METRICS",
    "SweepSetup",
    "VariantResult",
    "SweepReport",
    "setup_sweep",
    "compute_variant",
    "run_sweep",
]

#: The metric columns of every row, in table order.
METRICS = ("lw_mean_db", "lw_max_db", "dte_max_um", "critical_speed_rpm", "dte_rms_max_um",
           "ste_pp_max_um", "load_sharing_factor", "n_unconverged", "n_unstable", "n_modes",
           "n_unloaded_planets")


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepSetup:
    """What every variant of a sweep shares (scattered once to the workers).

    Parameters
    ----------
    spec : SweepSpec
    modal : ModalBasis or None
        The shared modal basis (``settings.modal_basis == "shared"``), built at the base gear
        set's mean mesh stiffness; None when every variant builds its own.
    """

    spec: SweepSpec
    modal: Any = None


@dataclass(frozen=True, slots=True, kw_only=True)
class VariantResult:
    """One row of a sweep.

    Parameters
    ----------
    variant_id : str
    status : {"ok", "error"}
    error : str
        The failure's message ("" when ok).
    metrics : mapping of str to float
        :data:`METRICS` (NaN when failed).
    lw_db, dte_pp_um : ndarray, shape (n_speeds,)
        Sound power level and peak-to-peak DTE (largest mesh) per speed; NaN where not
        converged or stable (and Lw NaN at rounding level).
    notes : str
    elapsed_s : float
        Compute time of the variant on its worker, s.
    """

    variant_id: str
    status: str
    error: str = ""
    metrics: Mapping[str, float] = field(default_factory=dict)
    lw_db: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    dte_pp_um: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    notes: str = ""
    elapsed_s: float = float("nan")

    def __post_init__(self) -> None:
        # plain dict (picklable for the workers; MappingProxyType is not)
        object.__setattr__(self, "metrics", {k: float(self.metrics.get(k, math.nan))
                                             for k in METRICS})
        for name in ("lw_db", "dte_pp_um"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.flags.writeable = False
            object.__setattr__(self, name, a)


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepReport:
    """What :func:`run_sweep` did."""

    path: Path
    total: int
    already: int
    computed: int
    errors: int
    lost: Mapping[str, str] = field(default_factory=dict)
    file_changed: bool = False
    csv: Path | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "lost", MappingProxyType(dict(self.lost)))


# --------------------------------------------------------------------------------------------
# one variant
# --------------------------------------------------------------------------------------------
def _build_modal(gs: Any, exc: Any, settings: Any) -> Any:
    from gearwhine.simulate.modal import build_modal_basis
    from gearwhine.simulate.runup import basis_fmax_hz

    # the same basis rule as `gearwhine simulate`: modes up to 1.5 f_max
    return build_modal_basis(gs, mean_stiffness_n_per_m=exc.mean_stiffness_n_per_m,
                             model=settings.model, fmax_hz=basis_fmax_hz(settings.fmax_hz))


def setup_sweep(spec: SweepSpec) -> SweepSetup:
    """The shared inputs of a sweep: the spec, and the shared modal basis when asked for."""
    if spec.settings.modal_basis != "shared":
        return SweepSetup(spec=spec)
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import gearset_from_dict

    gs = gearset_from_dict(spec.base, source=spec.gearset_path)
    exc = compute_excitation(gs)
    return SweepSetup(spec=spec, modal=_build_modal(gs, exc, spec.settings))


def _same_structure(a: Any, b: Any) -> bool:
    """Equality of lumped / housing parameter records (arrays compared exactly)."""
    import dataclasses

    if dataclasses.is_dataclass(a) and type(a) is type(b):
        return all(_same_structure(getattr(a, f.name), getattr(b, f.name))
                   for f in dataclasses.fields(a) if f.name not in ("mesh_stiffness_n_per_m",
                                                                     "source"))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same_structure(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same_structure(x, y) for x, y in zip(a, b,
                                                                                 strict=True))
    return a == b


def _check_shared(setup: SweepSetup, gs: Any) -> None:
    """The shared basis holds for a variant only if it changes nothing but mesh stiffness."""
    from gearwhine.simulate.gearset import gearset_from_dict
    from gearwhine.simulate.lumped import lumped_params_from_gearset
    from gearwhine.simulate.modal import housing_params_from_gearset

    spec = setup.spec
    base = gearset_from_dict(spec.base, source=spec.gearset_path)
    k = np.asarray(setup.modal.mesh_stiffness_n_per_m, float)
    same = (_same_structure(lumped_params_from_gearset(base, mean_stiffness_n_per_m=k),
                            lumped_params_from_gearset(gs, mean_stiffness_n_per_m=k))
            and _same_structure(housing_params_from_gearset(base),
                                housing_params_from_gearset(gs)))
    if not same:
        raise GearwhineInputError(
            "this variant changes the lumped or housing model, not only the mesh stiffness: "
            "the shared modal basis does not hold; set [sweep] modal_basis = \"per-variant\"")


def compute_variant(setup: SweepSetup, variant: Variant) -> VariantResult:
    """Run one variant through the chain; a failure becomes an error row, never an exception.

    Parameters
    ----------
    setup : SweepSetup
    variant : Variant

    Returns
    -------
    VariantResult
    """
    t0 = time.perf_counter()
    try:
        res = _compute(setup, variant)
    except (GearwhineInputError, ValueError, RuntimeError, ArithmeticError,
            np.linalg.LinAlgError) as exc:
        msg = " ".join(str(exc).split()) or type(exc).__name__
        nan = np.full(setup.spec.speeds_rpm.size, np.nan)
        return VariantResult(variant_id=variant.variant_id, status="error",
                             error=f"{type(exc).__name__}: {msg}", lw_db=nan, dte_pp_um=nan,
                             elapsed_s=time.perf_counter() - t0)
    return VariantResult(variant_id=variant.variant_id, status="ok", metrics=res["metrics"],
                         lw_db=res["lw_db"], dte_pp_um=res["dte_pp_um"], notes=res["notes"],
                         elapsed_s=time.perf_counter() - t0)


def _compute(setup: SweepSetup, variant: Variant) -> dict[str, Any]:
    from gearwhine.simulate.excitation import compute_excitation
    from gearwhine.simulate.gearset import gearset_from_dict
    from gearwhine.simulate.runup import (
        ROUNDOFF_LEVEL,
        acoustic_setup,
        housing_relative_level,
        radiated_power,
        run_up,
    )

    spec = setup.spec
    st = spec.settings
    gs = gearset_from_dict(variant_gearset_dict(spec, variant), source=spec.gearset_path)
    from gearwhine.simulate.excitation import UnloadedPlanetWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnloadedPlanetWarning)
        exc = compute_excitation(gs)
    # a planet whose errors exceed the mesh deflection is modelled without mesh springs (as
    # `gearwhine simulate` does); the row says so instead of failing
    notes = [" ".join(str(w.message).split()) for w in caught
             if issubclass(w.category, UnloadedPlanetWarning)]
    for w in caught:
        if not issubclass(w.category, UnloadedPlanetWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    n_unloaded = len(notes)
    if setup.modal is not None:
        _check_shared(setup, gs)
        modal = setup.modal
    else:
        modal = _build_modal(gs, exc, st)
    ac = acoustic_setup(gs)
    speeds = spec.speeds_rpm
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the row's flags say what the warnings would
        ru = run_up(gs, exc, modal, speeds, n_harmonics=st.harmonics, method=st.method,
                    stability=st.stability)
        pw = radiated_power(ru, modal.surface_shapes, modal.surface_area_m2, ac["critical_hz"],
                            model=ac["model"], exponent=ac["exponent"])
    good = np.asarray(ru.good, bool)
    if not good.any():
        raise RuntimeError(f"no converged, stable speed among the {speeds.size} speeds "
                           f"({int((~ru.converged).sum())} unconverged, "
                           f"{int((~ru.stable).sum())} unstable)")
    dte = np.asarray(ru.dte, float)                       # (S, 2N, n_pos), m
    pp = (dte.max(axis=-1) - dte.min(axis=-1)) * 1e6      # (S, 2N), um
    rms = dte.std(axis=-1) * 1e6
    pp_speed = np.where(good, pp.max(axis=1), np.nan)
    i_crit = int(np.nanargmax(pp_speed))
    lw = np.where(good, np.asarray(pw.lw_db, float), np.nan)
    level = housing_relative_level(ru, modal)
    if not level[1] >= ROUNDOFF_LEVEL:
        lw = np.full_like(lw, np.nan)
        notes.append(f"Lw not computed: the radiating surface moves at rounding level "
                     f"({level[1]:.1e} of the mesh deflections; the lumped model's rigid ring "
                     "radiates nothing for this phasing, use model = \"full\")")
    # a separated mesh (unloaded planet) has no spring and no STE the chain uses
    ste = np.asarray(exc.ste_m)[exc.loaded_meshes]
    ste_pp = (ste.max(axis=1) - ste.min(axis=1)).max() * 1e6
    with np.errstate(divide="ignore"):
        lw_mean = (10.0 * math.log10(float(np.nanmean(10.0 ** (lw / 10.0))))
                   if np.isfinite(lw).any() else math.nan)
    n_bad_c = int((~ru.converged).sum())
    n_bad_s = int((~ru.stable).sum())
    if n_bad_c or n_bad_s:
        notes.append(f"{n_bad_c} unconverged and {n_bad_s} unstable speeds left out")
    metrics = {
        "lw_mean_db": lw_mean,
        "lw_max_db": float(np.nanmax(lw)) if np.isfinite(lw).any() else math.nan,
        "dte_max_um": float(pp_speed[i_crit]),
        "critical_speed_rpm": float(speeds[i_crit]),
        "dte_rms_max_um": float(np.nanmax(np.where(good, rms.max(axis=1), np.nan))),
        "ste_pp_max_um": float(ste_pp),
        "load_sharing_factor": float(exc.load_sharing_factor),
        "n_unconverged": float(n_bad_c), "n_unstable": float(n_bad_s),
        "n_modes": float(modal.n_modes),
        "n_unloaded_planets": float(n_unloaded),
    }
    return {"metrics": metrics, "lw_db": lw, "dte_pp_um": pp_speed, "notes": "; ".join(notes)}


# --------------------------------------------------------------------------------------------
# the sweep
# --------------------------------------------------------------------------------------------
def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    csv: str | Path | None = None,
    client: Any = None,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    log: Callable[[str], None] | None = None,
    flush_s: float = 5.0,
    variants: Sequence[Variant] | None = None,
) -> SweepReport:
    """Compute every variant of ``spec`` missing from ``out`` and write the sweep file.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        SWEEP.h5 (:mod:`gearwhine.io.sweep_h5`); created, or resumed: variants already in it
        are not recomputed and their stored values are kept as they are.
    csv : path, optional
        Also write the table as CSV.
    client : distributed.Client, optional
        Use this client; else one is made for ``scheduler`` (an address) or a local cluster of
        ``n_workers`` processes (:func:`gearwhine.batch.engine.open_client`).
    progress : callable (done, total), optional
        Called as variants finish (``total``: the variants to compute).
    log : callable (str), optional
        Messages (cluster, dashboard link, resume counts).
    flush_s : float
        The file is rewritten (atomically) at most this often while results arrive, and at the
        end; a killed client loses at most the last ``flush_s`` of results, never the file.
    variants : sequence of Variant, optional
        Default :func:`expand_variants` ``(spec)``.

    Returns
    -------
    SweepReport
    """
    from gearwhine.io.sweep_h5 import read_sweep, write_sweep, write_sweep_csv

    out = Path(out)
    if not out.parent.is_dir():
        raise GearwhineInputError(f"--out {out}: directory {out.parent} does not exist")
    import os

    if not os.access(out.parent, os.W_OK):
        raise GearwhineInputError(f"--out {out}: directory {out.parent} is not writable")
    if csv is not None and not Path(csv).parent.is_dir():
        raise GearwhineInputError(f"--csv {csv}: directory {Path(csv).parent} does not exist")
    variants = tuple(variants) if variants is not None else expand_variants(spec)
    results: dict[str, VariantResult] = {}
    stored_text = None
    if out.exists():
        stored = read_sweep(out, identity=spec.identity_sha256())
        results.update(stored.results)
        stored_text = stored.spec_toml
    todo = [v for v in variants if v.variant_id not in results]
    already = len(variants) - len(todo)
    _log(log, f"sweep: {len(variants)} variants, {already} already in {out}, "
              f"{len(todo)} to compute")
    lost: dict[str, str] = {}
    changed = False
    n_new = 0
    if todo:
        from gearwhine.batch.engine import map_tasks, open_client

        last = [time.monotonic()]

        def on_result(_key: str, res: VariantResult) -> None:
            nonlocal changed, n_new
            results[res.variant_id] = res
            n_new += 1
            if time.monotonic() - last[0] >= flush_s:
                write_sweep(out, spec, variants, results)
                changed = True
                last[0] = time.monotonic()

        with open_client(client=client, scheduler=scheduler, n_workers=n_workers,
                         log=log) as cl:
            if spec.settings.modal_basis == "shared":
                _log(log, f"sweep: building the shared modal basis ({spec.settings.model} "
                          "model, once, in the client)")
            setup = setup_sweep(spec)
            try:
                lost = map_tasks(cl, compute_variant, setup,
                                 {v.variant_id: v for v in todo}, on_result=on_result,
                                 progress=progress, key_prefix="variant")
            finally:
                if n_new:
                    write_sweep(out, spec, variants, results)
                    changed = True
    elif stored_text != spec.text or not out.exists():
        write_sweep(out, spec, variants, results)
        changed = True
    csv_path = None
    if csv is not None:
        csv_path = write_sweep_csv(csv, spec, variants, results)
    n_err = sum(1 for v in variants if v.variant_id in results
                and results[v.variant_id].status != "ok")
    return SweepReport(path=out, total=len(variants), already=already, computed=n_new,
                       errors=n_err, lost=lost, file_changed=changed, csv=csv_path)


def _log(log: Callable[[str], None] | None, msg: str) -> None:
    if log is not None:
        log(msg)
