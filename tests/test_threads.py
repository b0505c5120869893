"""The one thread limiter of the package (``_threads.py``)."""

from threadpoolctl import threadpool_info

from local_procrustes._threads import limit_threads


def _blas_threads():
    return {(p["internal_api"], p["filepath"]): p["num_threads"] for p in threadpool_info()}


def test_limit_threads_limits_every_pool_and_restores_it():
    import numpy  # noqa: F401  (loads the BLAS whose pool is limited)

    before = _blas_threads()
    assert before, "no BLAS/OpenMP pool found to limit"
    # A limit the pools do not have already (OMP_NUM_THREADS=1 may have set 1).
    n = 1 if max(before.values()) > 1 else 2
    with limit_threads(n):
        assert set(_blas_threads().values()) == {n}
    assert _blas_threads() == before
