"""The vectorised Gaussian mixture (eqs. 6-7, 9) against scikit-learn's stock one.

``test_vectorised_em_equals_stock_em`` is the equality test that ``pyproject.toml``'s
bound on scikit-learn refers to: ``local/_mixture.py`` overrides private
``GaussianMixture`` methods, so a new scikit-learn minor version is admitted only
once this test passes on it.
"""

import numpy as np
import pytest
from sklearn.mixture import GaussianMixture

from local_procrustes import LocalProcrustes
from local_procrustes.datasets import paired_samples
from local_procrustes.local import _mixture
from local_procrustes.robots import planar_2link


@pytest.fixture(scope="module")
def fitted():
    Xs, Xt = paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 300, random_state=1)
    return LocalProcrustes(latent_dim=3, n_min=7, random_state=0).fit(Xs, Xt)


def three_blobs():
    rng = np.random.default_rng(0)
    blobs = [([0, 0], 60), ([2, 1], 50), ([0, 3], 40)]
    Z = np.concatenate([rng.normal(c, 0.3, size=(n, 2)) for c, n in blobs])
    init = {
        "weights_init": np.full(3, 1 / 3),
        "means_init": np.array([[0.2, 0.1], [1.8, 1.0], [0.1, 2.8]]),
        "precisions_init": np.stack([np.eye(2) * 5] * 3),
    }
    return Z, init


def test_mixture_terms_match_scikit_learn(fitted):
    # The vectorised log-densities (eqs. 6, 7, 9) against the stock GaussianMixture.
    model = fitted
    Xq, _ = paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 200, random_state=5)
    Z = model.pca_.transform(Xq)
    stock = GaussianMixture(n_components=model.n_clusters_, covariance_type="full")
    for name in ("weights_", "means_", "covariances_", "precisions_cholesky_", "precisions_"):
        setattr(stock, name, getattr(model.gmm_, name))
    # The expanded quadratic form loses ~eps * (extent / width)^2 ~ 1e-11 here.
    np.testing.assert_allclose(model.score_samples(Xq), stock.score_samples(Z), atol=1e-8)
    np.testing.assert_allclose(model.responsibilities(Xq), stock.predict_proba(Z), atol=1e-8)


def test_vectorised_em_equals_stock_em():
    Z, init = three_blobs()
    kw = dict(n_components=3, tol=1e-10, max_iter=30, reg_covar=1e-6, **init)
    fast = _mixture.VectorisedGaussianMixture(init_params="random_from_data", **kw).fit(Z)
    stock = GaussianMixture(**kw).fit(Z)
    # Same EM iterations (scikit-learn's loop): same number of steps, same end.
    assert fast.n_iter_ == stock.n_iter_
    assert fast.converged_ == stock.converged_
    assert fast.lower_bound_ == pytest.approx(stock.lower_bound_, rel=1e-12)
    np.testing.assert_allclose(fast.means_, stock.means_, atol=1e-9)
    np.testing.assert_allclose(fast.covariances_, stock.covariances_, atol=1e-9)
    np.testing.assert_allclose(fast.weights_, stock.weights_, atol=1e-9)
    np.testing.assert_allclose(fast.predict_proba(Z), stock.predict_proba(Z), atol=1e-9)


def test_mixture_from_labels_is_the_clusters_moments():
    Z, _ = three_blobs()
    labels = np.repeat(np.arange(3), [60, 50, 40])
    mix = _mixture.mixture_from_labels(Z, labels, 3, reg_covar=1e-6)
    for k in range(3):
        rows = Z[labels == k]
        np.testing.assert_allclose(mix.means[k], rows.mean(axis=0), atol=1e-12)
        cov = np.cov(rows.T, bias=True) + 1e-6 * np.eye(2)
        np.testing.assert_allclose(mix.covariances[k], cov, atol=1e-12)
        prec = mix.precisions_cholesky[k] @ mix.precisions_cholesky[k].T
        np.testing.assert_allclose(prec @ cov, np.eye(2), atol=1e-9)
    np.testing.assert_allclose(mix.weights, np.array([60, 50, 40]) / 150, atol=1e-15)


def test_dropping_components_copies_and_renormalises():
    Z, init = three_blobs()
    gmm = _mixture.VectorisedGaussianMixture(
        n_components=3, init_params="random_from_data", max_iter=5, **init
    ).fit(Z)
    same, labels, dropped = _mixture.drop_small_components(gmm, Z, n_min=10)
    assert same is gmm and dropped == 0
    np.testing.assert_array_equal(labels, gmm.predict(Z))
    # An n_min above the smallest blob drops it: a copy, renormalised, the original intact.
    counts = np.bincount(labels, minlength=3)
    fewer, labels2, dropped = _mixture.drop_small_components(gmm, Z, n_min=counts.min() + 1)
    assert dropped == 1
    assert fewer is not gmm and gmm.weights_.size == 3 and fewer.weights_.size == 2
    assert fewer.weights_.sum() == pytest.approx(1.0, abs=1e-15)
    assert set(np.unique(labels2)) <= set(range(fewer.weights_.size))


def test_singular_covariance_gets_a_clear_error():
    with pytest.raises(ValueError, match="increase reg_covar"):
        _mixture.precisions_cholesky(np.zeros((1, 2, 2)))


def test_support_quantiles_are_the_training_log_likelihood_quantiles(fitted):
    model = fitted
    Xs, _ = paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 300, random_state=1)
    levels = _mixture.support_quantiles(model.gmm_, model.pca_.transform(Xs))
    np.testing.assert_allclose(levels, np.quantile(model.score_samples(Xs), _mixture.SUPPORT_GRID))
    np.testing.assert_array_equal(levels, model.support_quantiles_)


def test_e_step_normalisation_in_one_pass_equals_the_two_step_form():
    # log_resp = log_p - logsumexp_k(log_p): the fused kernel must give the very
    # numbers of log_normaliser followed by the broadcast subtraction.
    from local_procrustes.local import _kernels

    rng = np.random.default_rng(3)
    log_p = rng.normal(scale=40.0, size=(200, 30))
    log_p[:5] = -1e4  # rows far from every component
    want_norm = _kernels.log_normaliser(log_p)
    want = log_p - want_norm[:, None]
    got = log_p.copy()
    got_norm = _kernels.normalise_log_rows(got)
    np.testing.assert_array_equal(got_norm, want_norm)
    np.testing.assert_array_equal(got, want)
