"""The simulation chain of Neufond et al. 2019 (DOI 10.1177/0954406219853313). numpy/scipy only.

Modules are imported on use, e.g. ``from gearwhine.simulate.gearset import load_gearset``.
"""

__all__: list[str] = []
