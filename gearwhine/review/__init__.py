"""Overlay figures, the comparison report and the Rerun timeline (matplotlib / rerun here only)."""

__all__: list[str] = []
