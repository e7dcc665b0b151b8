"""Small array helpers shared by the records of every subpackage (numpy only)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["readonly_copy"]


def readonly_copy(a: Any) -> NDArray:
    """A read-only copy of ``a``: what frozen records store, so no caller can change them."""
    arr = np.array(a, copy=True)
    arr.setflags(write=False)
    return arr
