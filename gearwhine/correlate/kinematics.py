"""Planetary kinematics for order analysis: which shaft an order refers to.

Ring fixed, sun input, carrier output (DESIGN.md cheat sheet):

.. math::

    f_c = f_s \\frac{Z_s}{Z_s + Z_r}, \\qquad f_{mesh} = Z_r f_c = Z_s (f_s - f_c),
    \\qquad f_{pp} = N f_c .

A *reference* is the shaft (or event) whose speed defines order 1: ``"sun"`` (input),
``"carrier"`` (output), ``"mesh"`` (order 1 = mesh frequency) or ``"planet_pass"``. An order
``o_a`` of reference ``a`` is the order ``o_a f_a / f_b`` of reference ``b``. Seed set
(Zs = 27, Zr = 108, N = 3): mesh = sun order 21.6 = carrier order 108.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearwhine.errors import GearwhineInputError

__all__ = ["Reference", "REFERENCES", "PlanetaryKinematics", "kinematics_from_gearset"]

Reference = Literal["sun", "carrier", "mesh", "planet_pass"]
REFERENCES: tuple[str, ...] = ("sun", "carrier", "mesh", "planet_pass")


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanetaryKinematics:
    """Tooth counts and planet layout of a planetary stage with a fixed ring.

    Parameters
    ----------
    z_sun, z_ring : int
        Teeth on the sun and the ring.
    n_planets : int
        Number of planets N.
    planet_angles_deg : tuple of float, optional
        Planet positions on the carrier, degrees, planet 0 first. Default: equally spaced,
        ``360 n / N``.

    Examples
    --------
    >>> k = PlanetaryKinematics(z_sun=27, z_ring=108, n_planets=3)
    >>> round(k.convert_order(21.6, "sun", "carrier"), 9)
    108.0
    >>> round(k.convert_rpm(3000.0, "sun", "mesh") / 60, 6)       # mesh frequency, Hz
    1080.0
    """

    z_sun: int
    z_ring: int
    n_planets: int
    planet_angles_deg: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("z_sun", "z_ring", "n_planets"):
            v = getattr(self, name)
            if int(v) != v or int(v) < 1:
                raise GearwhineInputError(f"{name}={v!r} must be a positive integer")
            object.__setattr__(self, name, int(v))
        if self.z_ring <= self.z_sun:
            raise GearwhineInputError(
                f"z_ring={self.z_ring} must exceed z_sun={self.z_sun} for a planetary stage"
            )
        if self.planet_angles_deg is None:
            angles = tuple(360.0 * n / self.n_planets for n in range(self.n_planets))
        else:
            angles = tuple(float(a) for a in self.planet_angles_deg)
            if len(angles) != self.n_planets:
                raise GearwhineInputError(
                    f"planet_angles_deg has {len(angles)} angles for n_planets={self.n_planets}"
                )
        object.__setattr__(self, "planet_angles_deg", angles)

    @property
    def carrier_ratio(self) -> float:
        """``f_c / f_s = Zs / (Zs + Zr)``."""
        return self.z_sun / (self.z_sun + self.z_ring)

    def speed_ratio(self, reference: str) -> float:
        """Frequency of ``reference`` per unit sun frequency."""
        if reference not in REFERENCES:
            raise GearwhineInputError(f"reference={reference!r} is not one of {list(REFERENCES)}")
        c = self.carrier_ratio
        return {"sun": 1.0, "carrier": c, "mesh": self.z_ring * c,
                "planet_pass": self.n_planets * c}[reference]

    def convert_rpm(self, rpm: ArrayLike, source: str, target: str) -> NDArray[np.float64] | float:
        """Speed of ``target`` given the speed of ``source`` (rpm, or any speed unit)."""
        out = np.asarray(rpm, dtype=np.float64) * (
            self.speed_ratio(target) / self.speed_ratio(source)
        )
        return float(out) if out.ndim == 0 else out

    def convert_order(
        self, order: ArrayLike, source: str, target: str,
    ) -> NDArray[np.float64] | float:
        """Order of ``target`` at the same frequency as ``order`` of ``source``."""
        out = np.asarray(order, dtype=np.float64) * (
            self.speed_ratio(source) / self.speed_ratio(target)
        )
        return float(out) if out.ndim == 0 else out

    def mesh_order(self, reference: str, harmonic: int = 1) -> float:
        """Order of mesh harmonic ``harmonic`` in orders of ``reference``."""
        return float(harmonic) * float(self.convert_order(1.0, "mesh", reference))


def _get(obj: Any, *names: str) -> Any:
    for dotted in names:
        cur = obj
        ok = True
        for part in dotted.split("."):
            if isinstance(cur, dict):
                if part not in cur:
                    ok = False
                    break
                cur = cur[part]
            elif hasattr(cur, part):
                cur = getattr(cur, part)
            else:
                ok = False
                break
        if ok and cur is not None:
            return cur
    return None


def kinematics_from_gearset(gearset: Any) -> PlanetaryKinematics:
    """Tooth counts and planet angles from H2's ``GearSet`` (or a dict of the same layout).

    Parameters
    ----------
    gearset : GearSet or mapping
        Read: ``sun.teeth`` / ``ring.teeth`` / ``n_planets`` (or the flat ``z_sun``,
        ``z_ring``, ``n_planets``); planet angles from ``planet_angles_deg`` (or
        ``planet_angles_rad``) when present, else equally spaced.

    Returns
    -------
    PlanetaryKinematics
    """
    zs = _get(gearset, "z_sun", "sun.teeth", "sun.z", "sun.n_teeth", "teeth.sun")
    zr = _get(gearset, "z_ring", "ring.teeth", "ring.z", "ring.n_teeth", "teeth.ring")
    n = _get(gearset, "n_planets", "planets.count", "planet.count", "planets.n")
    ang = _get(gearset, "planet_angles_deg", "planets.angles_deg")
    if ang is None:
        rad = _get(gearset, "planet_angles_rad", "planets.angles_rad")
        if rad is not None:
            ang = tuple(float(np.degrees(a)) for a in np.asarray(rad, dtype=float).ravel())
    if n is None and ang is not None:
        n = len(tuple(ang))
    if zs is None or zr is None or n is None:
        raise GearwhineInputError(
            "gear set has no sun/ring tooth counts or planet count "
            f"(found z_sun={zs!r}, z_ring={zr!r}, n_planets={n!r})"
        )
    angles = None if ang is None else tuple(float(a) for a in np.asarray(ang).ravel())
    return PlanetaryKinematics(z_sun=int(zs), z_ring=int(zr), n_planets=int(n),
                               planet_angles_deg=angles)
