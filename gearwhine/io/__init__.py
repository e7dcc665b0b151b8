"""File formats and the campaign store.

======================  ==========================================================
``recording``           :class:`Recording`, :class:`Channel`, :class:`Sensor` records
======================  ==========================================================

Readers never resample or drop channels silently; samples are float64 in physical units.
"""

from gearwhine.io.recording import QUANTITIES, Channel, Recording, Sensor

__all__ = ["QUANTITIES", "Channel", "Recording", "Sensor"]
