"""The one place that limits the BLAS and OpenMP thread pools.

The LPA fit makes hundreds of tiny k-means, solve and EM calls, and its
prediction skinny products of a (rows, q) block with (q, K): on a few shared
cores the thread hand-offs cost more than they gain (prediction of 100 000
points with K ~ 350 measured 1.4-1.7x faster with one thread on 2 cores), and
sweeps run one task a worker. Everything that limits threads goes through
:func:`limit_threads`.
"""

from __future__ import annotations

from threadpoolctl import ThreadpoolController

_CONTROLLERS: list[ThreadpoolController] = []


def limit_threads(n_threads: int = 1):
    """Context limiting every BLAS and OpenMP pool to `n_threads` threads.

    The controller that inspects the loaded libraries is built once (building
    it costs ~15 ms, more than a small fit).
    """
    if not _CONTROLLERS:
        _CONTROLLERS.append(ThreadpoolController())
    return _CONTROLLERS[0].limit(limits=n_threads)
