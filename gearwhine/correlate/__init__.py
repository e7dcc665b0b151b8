"""Signal processing on recordings and on simulated signals. numpy/scipy only."""

__all__: list[str] = []
