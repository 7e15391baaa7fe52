"""Optional compilation of the numerical kernels with numba.

The kernels in :mod:`tdcr_model.rod` and :mod:`tdcr_model.shooting` are plain Python on scalars
and small arrays; numba compiles them (cached next to the modules) for a ~100x speed-up. Without
numba (or with ``NUMBA_DISABLE_JIT=1``) they run as ordinary Python: same results, slower.
"""

from __future__ import annotations

import logging

try:  # pragma: no cover - depends on the environment
    from numba import njit as _numba_njit

    JIT_AVAILABLE = True
except ImportError:  # pragma: no cover
    _numba_njit = None
    JIT_AVAILABLE = False
    logging.getLogger(__name__).warning(
        "numba is not installed: tdcr_model runs its kernels as plain Python (much slower)")


def njit(func):
    """``numba.njit(cache=True)`` when numba is available, else the function itself."""
    if _numba_njit is None:
        return func
    return _numba_njit(cache=True)(func)
