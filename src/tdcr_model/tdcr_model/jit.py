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


def njit(func=None, **options):
    """``numba.njit(cache=True, **options)`` when numba is available, else the function itself.

    Use as ``@njit`` or with numba options, e.g. ``@njit(inline="always")``.
    """
    if func is None:
        return lambda f: njit(f, **options)
    if _numba_njit is None:
        return func
    return _numba_njit(cache=True, **options)(func)
