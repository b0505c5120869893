"""Model files saved by older code load and predict what they predicted then.

The files of ``tests/data/legacy_*.npz`` and the expected numbers of
``tests/data/legacy_predictions.npz`` were written by
``tests/data/make_legacy_models.py`` with main at commit 484d5fc, before the
layered refactor of issue 11. They carry no content digest (the format gained
one later), so they also check that such files keep loading.
"""

from pathlib import Path

import numpy as np
import pytest

from local_procrustes import LocalProcrustes, load

DATA = Path(__file__).resolve().parent / "data"
EXPECTED = dict(np.load(DATA / "legacy_predictions.npz", allow_pickle=False))
NAMES = sorted(
    {key.split(".")[0] for key in EXPECTED if key.endswith(".predict") and "after" not in key}
)

# Same arithmetic in another order of operations differs by a few ulps; 1e-12
# is ~4500 ulps, far below any change of clustering or map (which moves the
# predictions by > 1e-6 on these 2-link arms).
RTOL = 1e-12


def _density_tolerance(model: LocalProcrustes) -> float:
    """Rounding bound of the mixture's log-densities, relative to their largest magnitude.

    A log-density goes through a Cholesky solve with each covariance: backward stable, so
    its rounding error is about kappa * eps of the terms it sums (kappa the condition
    number), whatever the result; terms and results are of the size of the largest
    log-density, and the few orders in which BLAS may sum them (CPU, library version) move
    it by a few such errors (10x margin). The responsibilities are exponentials of
    differences of log-densities, so their absolute error is bounded by the same.
    These models' kappa reaches 4.6e4 (a bound near 1e-10): still 1e4 times below any
    change of clustering.
    """
    kappa = float(np.max(np.linalg.cond(model.gmm_.covariances_)))
    return max(RTOL, 10.0 * kappa * np.finfo(np.float64).eps)


def test_every_class_has_a_legacy_file():
    classes = {type(load(DATA / f"legacy_{name}.npz")).__name__ for name in NAMES}
    assert classes == {"Procrustes", "LocalProcrustes", "LWPR"}


@pytest.mark.parametrize("name", NAMES)
def test_legacy_model_predicts_as_saved(name):
    model = load(DATA / f"legacy_{name}.npz")
    X = EXPECTED["query_joints" if name == "lwpr" else "query_source"]
    np.testing.assert_allclose(model.predict(X), EXPECTED[f"{name}.predict"], rtol=RTOL, atol=0)
    if isinstance(model, LocalProcrustes):
        expected = EXPECTED[f"{name}.score_samples"]
        tol = _density_tolerance(model) * np.abs(expected).max()
        np.testing.assert_allclose(model.score_samples(X), expected, rtol=0, atol=tol)
        np.testing.assert_allclose(
            model.responsibilities(X), EXPECTED[f"{name}.responsibilities"], rtol=0, atol=tol
        )


def test_legacy_incremental_model_continues_as_it_would_have():
    model = load(DATA / "legacy_lpa_partial_fit.npz")
    model.partial_fit(EXPECTED["next_source"], EXPECTED["next_target"])
    np.testing.assert_allclose(
        model.predict(EXPECTED["query_source"]),
        EXPECTED["lpa_partial_fit.after_update.predict"],
        rtol=RTOL,
        atol=0,
    )
