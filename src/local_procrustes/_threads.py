"""The one place that limits the BLAS and OpenMP thread pools.

The LPA fit makes hundreds of tiny k-means, solve and EM calls, and its
prediction skinny products of a (rows, q) block with (q, K): on a few shared
cores the thread hand-offs cost more than they gain (prediction of 100 000
points with K ~ 350 measured 1.4-1.7x faster with one thread on 2 cores), and
sweeps run one task a worker. Everything that limits threads goes through
:func:`limit_threads`.
"""

from __future__ import annotations

import sys

from threadpoolctl import ThreadpoolController

# (number of loaded Python modules, controller): BLAS/OpenMP libraries arrive with
# imports (Pinocchio brings libgomp, for one), so a controller built before such an
# import would not see them; rebuilding it on every call would cost more than a small fit.
_CACHE: list[tuple[int, ThreadpoolController]] = []


def limit_threads(n_threads: int = 1):
    """Context limiting every BLAS and OpenMP pool to `n_threads` threads.

    The controller that inspects the loaded libraries (~15 ms to build) is reused
    until a module has been imported since it was built.
    """
    n_modules = len(sys.modules)
    if not _CACHE or _CACHE[0][0] != n_modules:
        _CACHE[:] = [(n_modules, ThreadpoolController())]
    return _CACHE[0][1].limit(limits=n_threads)
