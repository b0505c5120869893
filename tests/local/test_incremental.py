"""Incremental LPA (``partial_fit``): the update rules of ``local/_incremental.py``."""

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from local_procrustes import LocalProcrustes, load
from local_procrustes.local import _incremental


def piecewise_affine(n, seed):
    """Four affine pieces on four separated squares (one a quadrant of [-1, 1]²)."""
    rng = np.random.default_rng(seed)
    Xs = rng.uniform(0.4, 1, size=(n, 2)) * rng.choice([-1.0, 1.0], size=(n, 2))
    q = 2 * (Xs[:, 0] > 0) + (Xs[:, 1] > 0)
    A = np.array(
        [[[1.0, 0.2], [0.0, 1.0]], [[0.5, 0], [0.3, 2]], [[2, 0], [0, 0.5]], [[1, -1], [1, 1]]]
    )
    b = np.array([[0.0, 0.0], [0.1, -0.2], [-0.3, 0.1], [0.2, 0.2]])
    Xt = np.einsum("nij,nj->ni", A[q], Xs) + b[q]
    return Xs, Xt


@pytest.mark.parametrize("order", ["random", "sorted"])
def test_stream_matches_batch_on_piecewise_affine_map(order, ee_rmse):
    Xs, Xt = piecewise_affine(800, seed=0)
    Xq, Xq_t = piecewise_affine(2000, seed=1)
    params = dict(c_min=1e-6, n_min=10, random_state=0)
    batch = LocalProcrustes(**params).fit(Xs, Xt)
    idx = np.arange(800) if order == "random" else np.argsort(Xs[:, 0] + 0.01 * Xs[:, 1])
    stream = LocalProcrustes(**params)
    for start in range(0, 800, 40):
        rows = idx[start : start + 40]
        stream.partial_fit(Xs[rows], Xt[rows])
    assert stream.pair_counts_.sum() == pytest.approx(800)
    assert stream.n_seen_ == 800
    # Separated exact pieces: the batch model is exact (up to the mixture's
    # far tails, ~1e-9), and so must be the streamed one.
    assert ee_rmse(batch.predict(Xq), Xq_t) < 1e-7
    np.testing.assert_allclose(stream.predict(Xq), Xq_t, atol=1e-6)


def test_partial_fit_after_fit_splits_when_error_rises():
    Xs, Xt = piecewise_affine(400, seed=2)
    # A fit on one quadrant needs one map; the rest of the plane forces splits
    # or new components.
    first = (Xs[:, 0] > 0) & (Xs[:, 1] > 0)
    est = LocalProcrustes(c_min=1e-6, n_min=10, random_state=0).fit(Xs[first], Xt[first])
    assert est.n_clusters_ == 1
    rest = np.flatnonzero(~first)
    for start in range(0, rest.size, 25):
        est.partial_fit(Xs[rest[start : start + 25]], Xt[rest[start : start + 25]])
    assert est.n_clusters_ >= 4
    Xq, Xq_t = piecewise_affine(2000, seed=3)
    np.testing.assert_allclose(est.predict(Xq), Xq_t, atol=1e-6)


def test_partial_fit_is_deterministic_and_round_trips(tmp_path):
    Xs, Xt = piecewise_affine(300, seed=4)

    def run():
        est = LocalProcrustes(c_min=1e-6, n_min=10, random_state=3)
        for start in range(0, 300, 30):
            est.partial_fit(Xs[start : start + 30], Xt[start : start + 30])
        return est

    a, b = run(), run()
    np.testing.assert_array_equal(a.coef_, b.coef_)
    path = tmp_path / "m.npz"
    a.save(path)
    c = load(path)
    Xq, _ = piecewise_affine(100, seed=5)
    np.testing.assert_array_equal(c.predict(Xq), a.predict(Xq))
    # A loaded model keeps streaming exactly as the original.
    a.partial_fit(Xq, Xq)
    c.partial_fit(Xq, Xq)
    np.testing.assert_array_equal(c.predict(Xq), a.predict(Xq))


def test_partial_fit_input_errors():
    Xs, Xt = piecewise_affine(100, seed=6)
    est = LocalProcrustes(n_min=10, random_state=0).partial_fit(Xs, Xt)
    with pytest.raises(ValueError, match="X has 3 features, but LocalProcrustes is expecting 2"):
        est.partial_fit(np.ones((5, 3)), Xt[:5])
    with pytest.raises(ValueError, match="X_target has 1 columns"):
        est.partial_fit(Xs[:5], Xt[:5, :1])
    with pytest.raises(ValueError, match="row-paired"):
        est.partial_fit(Xs[:5], Xt[:4])
    with pytest.raises(ValueError, match="requires y"):
        est.partial_fit(Xs[:5], None)
    with pytest.raises(NotFittedError):
        LocalProcrustes().support(Xs)


def test_support_and_return_support():
    Xs, Xt = piecewise_affine(400, seed=7)
    est = LocalProcrustes(c_min=1e-6, n_min=10, n_components_predict=1, random_state=0)
    est.fit(Xs, Xt)
    Y, sup = est.predict(Xs[:50], return_support=True)
    np.testing.assert_array_equal(Y, est.predict(Xs[:50]))
    np.testing.assert_allclose(sup.log_likelihood, est.score_samples(Xs[:50]))
    # With n_components_predict = 1 the mass is each row's largest responsibility (eq. 9)
    # of the full mixture (the same fit: n_components_predict does not change it).
    full = LocalProcrustes(c_min=1e-6, n_min=10, random_state=0).fit(Xs, Xt)
    np.testing.assert_allclose(sup.mass, full.responsibilities(Xs[:50]).max(axis=1), rtol=1e-12)
    # The stored levels are the training pairs' own quantiles.
    train = est.score_samples(Xs)
    assert est.support_threshold(0.5) == pytest.approx(np.quantile(train, 0.5))
    far = est.support(Xs[:5] + 10.0).log_likelihood
    assert np.all(far < est.support_threshold(0.0))


def test_an_update_returns_a_new_model_and_leaves_its_input_alone():
    # The estimator stores what update returns; update itself writes nothing it was given.
    Xs, Xt = piecewise_affine(200, seed=8)
    est = LocalProcrustes(c_min=1e-6, n_min=10, random_state=0).fit(Xs, Xt)
    stats = _incremental.Stats(**{f: getattr(est, f"{f}_") for f in _incremental.STAT_FIELDS})
    before = {f: np.copy(getattr(stats, f)) for f in _incremental.STAT_FIELDS}
    gmm_means = est.gmm_.means_.copy()
    more_s, more_t = piecewise_affine(60, seed=9)
    params = _incremental.UpdateParams(1e-6, 10, "rmse", 1e-12, 1e-6)
    new = _incremental.update(
        stats, est.gmm_, None, None, more_s, more_t, params=params, random_state=0
    )
    for f in _incremental.STAT_FIELDS:
        np.testing.assert_array_equal(getattr(stats, f), before[f])
    np.testing.assert_array_equal(est.gmm_.means_, gmm_means)
    assert new.gmm is not est.gmm_
    assert new.stats.n_seen == 260 and new.stats.n_updates == 1
    assert new.labels.shape == (60,)
    assert new.maps.coef.shape == (new.stats.K, 2, 2)
