"""The one interpolant of log rows at fractional row positions.

A local polynomial in the row index (a quintic through six consecutive rows, on
the smooth side of any kink: ENO stencils). :func:`pair_by_time` finds sub-sample
positions on it and :meth:`Correspondences.take` / ``lpa fit --pairs`` build the
rows there with :func:`interpolate_rows`, so that a position means the same row
wherever it is used. Hand-written: the interpolant must be the ENO one (a global
spline rings for samples around a pause) and its minimisation vectorised over all
pairs, which SciPy's splines and minimisers do not offer.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_2d_float

__all__ = ["NODES", "coefficients", "evaluate", "interpolate_rows", "roughness", "stencil_start"]

# The local interpolant: a polynomial through NODES consecutive rows (a quintic: its error,
# O(h^6) in the sample spacing, stays ~1e-13 of the signal on the benchmark's logs, where a
# cubic's O(h^4) left ~1e-10, enough to derail a GP fitted on noise-free pairs).
NODES = 6
# Coefficients c of sum_p c_p x^p through nodes x = 0 .. NODES - 1: _VANDERMONDE_INV @ values.
_VANDERMONDE_INV = np.linalg.inv(np.vander(np.arange(float(NODES)), NODES, increasing=True))
# First rows of the stencils holding the interval [k, k + 1], relative to k, centred first.
_OFFSETS = -np.array(sorted(range(NODES - 1), key=lambda o: (abs(o - (NODES // 2 - 1)), o)))
# ENO picks another stencil than the centred one only if it is smoother than this many times
# the log's median roughness: rougher stencils are floored there, ties go to the most centred.
# On a noisy log every stencil's fifth difference is noise of one distribution and the plain
# ENO choice is random; a stencil with the interval at its end multiplies the noise variance
# of an interpolated row by up to 2.5 (the centred one by 0.71–0.92), which cost LPA fitted on
# the rows 1.59x against 0.95x the true pairs (2-link, N = 10 000, 1 mrad noise). A noise-free
# kink makes its stencils 1e4x the median or more (ENO still avoids it), and in smooth stretches
# the centred stencil is the most accurate (Lagrange product 3.5 mid-interval against 14.8).
_ENO_FLOOR = 10.0


def _column_scale(X: np.ndarray) -> np.ndarray:
    scale = X.std(axis=0)
    top = float(scale.max()) if scale.size else 0.0
    return np.maximum(scale, 0.1 * top) if top > 0 else np.ones(X.shape[1])


def roughness(X: np.ndarray) -> np.ndarray:
    """|highest difference| of every stencil of X (columns scaled by their spread)."""
    Z = X / _column_scale(X)
    diff = np.diff(Z, n=NODES - 1, axis=0)
    return np.abs(diff).sum(axis=1)


def stencil_start(X: np.ndarray, k: np.ndarray, rough: np.ndarray | None = None) -> np.ndarray:
    """First row of the stencil that interpolates the interval ``[k, k + 1]`` of X.

    ENO choice (Harten et al., J. Comput. Phys. 71, 1987): of the stencils holding
    the interval, the one whose highest difference is smallest, i.e. the smoothest
    side; but the centred one wherever it is no rougher than 10x the log's median
    (``_ENO_FLOOR``: on a noisy log the plain choice follows the noise). A pause or a
    change of speed in the log is a kink in the rows as a function of the row index;
    a polynomial across it is off by O(h) there (a global spline rings on for
    several samples), while the stencil on the smooth side keeps its full order.
    Columns are scaled by their spread (floored at a tenth of the largest), so
    units do not choose.
    """
    n = X.shape[0]
    rough = roughness(X) if rough is None else rough
    floor = _ENO_FLOOR * float(np.median(rough)) if rough.size else 0.0
    cand = k[:, None] + _OFFSETS
    valid = (cand >= 0) & (cand <= n - NODES)
    cost = np.where(valid, np.maximum(rough[np.clip(cand, 0, n - NODES)], floor), np.inf)
    return cand[np.arange(k.size), np.argmin(cost, axis=1)]


def coefficients(X: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Coefficients, shape (n, NODES, n_cols), of the polynomials through the stencils."""
    nodes = X[start[:, None] + np.arange(NODES)]
    return np.einsum("ab,nbc->nac", _VANDERMONDE_INV, nodes)


def evaluate(coef: np.ndarray, x: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Value (or a derivative) of the polynomials at their local coordinates x."""
    p = np.arange(NODES)
    factor = np.ones(NODES)
    for d in range(derivative):
        factor = factor * np.maximum(p - d, 0)
    powers = factor * np.asarray(x, dtype=np.float64)[..., None] ** np.maximum(p - derivative, 0)
    return np.einsum("n...a,nac->n...c", powers, coef)


def interpolate_rows(X, positions) -> np.ndarray:
    """Rows of a log at fractional row positions, by a local polynomial in the row index.

    Position ``k + t`` (``0 <= t < 1``) is read from the quintic through six
    consecutive rows holding rows ``k`` and ``k + 1``, chosen on the smooth side of
    any kink (ENO: the stencil of smallest fifth difference, but the centred one
    where that is no rougher than 10x the log's median), the same for every
    column, so an interpolated row is one consistent row of the log. Whole
    positions give the logged rows exactly. Logs of fewer than 6 rows are
    interpolated linearly.

    Parameters
    ----------
    X : array-like of shape (n_rows, n_cols)
        The log, rows in time order.
    positions : array-like of shape (n,)
        Fractional 0-based row positions in ``[0, n_rows - 1]``.

    Returns
    -------
    ndarray of shape (n, n_cols)

    Raises
    ------
    ValueError
        If a position is not finite or lies outside the log.
    """
    X = as_2d_float(X, "X")
    u = np.asarray(positions, dtype=np.float64).reshape(-1)
    n = X.shape[0]
    if not np.all(np.isfinite(u)) or np.any((u < 0) | (u > n - 1)):
        raise ValueError(
            f"positions must be finite and within the {n} rows of the log, 0 .. {n - 1}"
        )
    k = np.minimum(np.floor(u).astype(np.intp), max(n - 2, 0))
    if n < NODES:
        if n == 1:
            return np.repeat(X, u.size, axis=0)
        t = (u - k)[:, None]
        return (1 - t) * X[k] + t * X[k + 1]
    start = stencil_start(X, k)
    out = evaluate(coefficients(X, start), u - start)
    whole = u == np.round(u)  # logged rows exactly, not up to rounding
    out[whole] = X[u[whole].astype(np.intp)]
    return out
