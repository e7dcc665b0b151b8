"""gearwhine: planetary-gear whine, from multi-mesh excitation to bench correlation.

Subpackages
-----------
simulate   the paper's chain (Neufond et al. 2019, DOI 10.1177/0954406219853313): mesh phasing,
           multi-mesh loaded contact, STE and mesh stiffness, modal basis, iterative spectral
           method, planet-pass modulation, acoustic power. numpy/scipy only.
io         bench recordings (WAV, CSV, HDF5, MCAP, MDF4, TDMS, UFF58) and the HDF5 campaign store.
correlate  tacho -> rpm, order tracking, waterfalls, planetary sidebands, sim-vs-measured scores.
           numpy/scipy only.
review     overlay figures, the comparison report, the Rerun timeline.

Nothing runs at import; subpackages are imported on use.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]
