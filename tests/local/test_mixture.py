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


# -- the fused E step (issue 13) ------------------------------------------------------------
def _planted(n=600, K=12, d=3, seed=0):
    """Rows drawn from K planted Gaussians, the mixture they were drawn from, and a few far rows."""
    rng = np.random.default_rng(seed)
    means = rng.uniform(-3.0, 3.0, size=(K, d))
    labels = rng.integers(K, size=n)
    Z = means[labels] + rng.normal(scale=0.3, size=(n, d))
    Z[:4] += 40.0  # far from every component: only the largest term survives the cut
    covs = np.stack([np.eye(d) * 0.09] * K)
    weights = np.bincount(labels, minlength=K) / n
    return Z, weights, means, _mixture.precisions_cholesky(covs)


def _three_pass_m_step(log_p, Z):
    """The E and M steps as they ran before the fusion: normalise, sparse exp, sparse products."""
    from scipy import sparse

    from local_procrustes.local import _kernels

    log_resp = log_p.copy()
    log_norm = _kernels.normalise_log_rows(log_resp)
    resp = sparse.csr_array(_kernels.sparse_exp(log_resp), shape=log_resp.shape)
    return log_norm, log_resp.argmax(axis=1), _mixture.gaussian_parameters(Z, resp, 1e-6)


def test_fused_e_step_kernel_gives_the_numbers_of_the_three_passes():
    # Given the same log-densities, the fused kernel adds the same terms in the same
    # order as normalise_log_rows + sparse_exp + SciPy's CSC products: equal to the bit.
    from local_procrustes.local import _kernels

    Z, weights, means, prec = _planted()
    log_p = _mixture.log_weighted_densities(Z, _mixture.density(weights, means, prec))
    want_norm, want_labels, want = _three_pass_m_step(log_p, Z)
    K, d = means.shape
    center = Z.mean(axis=0)
    iu, ju = np.triu_indices(d)
    log_norm, labels = np.empty(len(Z)), np.empty(len(Z), dtype=np.intp)
    nk, s1, s2 = np.zeros(K), np.zeros((K, d)), np.zeros((K, iu.size))
    _kernels.responsibility_moments(log_p, Z - center, iu, ju, log_norm, labels, nk, s1, s2)
    got = _mixture.parameters_from_sums(center, nk, s1, s2, 1e-6)
    np.testing.assert_array_equal(log_norm, want_norm)
    np.testing.assert_array_equal(labels, want_labels)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)


@pytest.mark.parametrize("block_rows", [1, 7, 256, None])
def test_blocked_e_step_equals_the_whole_one_within_product_rounding(block_rows):
    # A block's product F[b] @ Q may sum its q terms in another order than the whole
    # product does, so log_p moves by at most gamma_q * (|F| @ |Q|), gamma_q = q eps /
    # (1 - q eps) (Higham, Accuracy and Stability, eq. 3.5). A log-sum-exp moves by at
    # most the largest move of its terms; every responsibility r = exp(log_p - norm) by
    # a factor within exp(±2 bound), hence the soft counts by that relative amount.
    Z, weights, means, prec = _planted()
    dens = _mixture.density(weights, means, prec)
    F = _mixture.quadratic_features(Z, dens.center)
    q = F.shape[1]
    eps = np.finfo(np.float64).eps
    bound = (q * eps / (1 - q * eps)) * (np.abs(F) @ np.abs(dens.Q))
    want_norm, want_labels, (want_nk, want_means, want_covs) = _three_pass_m_step(F @ dens.Q, Z)
    step = _mixture.e_step(Z, dens, block_rows)
    row_bound = bound.max(axis=1)
    assert np.all(np.abs(step.log_norm - want_norm) <= row_bound + 4 * eps * np.abs(want_norm))
    np.testing.assert_array_equal(step.labels, want_labels)
    np.testing.assert_array_equal(step.argmax(axis=1), want_labels)
    nk, got_means, got_covs = _mixture.parameters_from_sums(
        step.center, step.nk, step.first, step.second, 1e-6
    )
    rel = 2.5 * row_bound.max() + 8 * eps
    np.testing.assert_allclose(nk, want_nk, rtol=rel)
    scale = np.abs(Z).max()
    np.testing.assert_allclose(got_means, want_means, rtol=0, atol=4 * rel * scale)
    np.testing.assert_allclose(got_covs, want_covs, rtol=0, atol=8 * rel * scale**2)


def test_fused_em_fits_what_the_dense_em_fits():
    # The same EM (scikit-learn's loop) with its E step fused or dense (the base class's
    # _e_step, (n, K) log-responsibilities): same iterations, labels and components.
    from sklearn.mixture._base import BaseMixture

    class DenseEStep(_mixture.VectorisedGaussianMixture):
        _e_step = BaseMixture._e_step

    Z, weights, means, prec = _planted(n=900, K=15)
    init = dict(
        n_components=15,
        weights_init=weights,
        means_init=means,
        precisions_init=prec @ np.swapaxes(prec, 1, 2),
        tol=1e-6,
        max_iter=300,
        init_params="random_from_data",
    )
    fused = _mixture.VectorisedGaussianMixture(**init).fit(Z)
    dense = DenseEStep(**init).fit(Z)
    assert fused.converged_ and dense.converged_ and fused.n_iter_ == dense.n_iter_
    np.testing.assert_array_equal(fused.predict(Z), dense.predict(Z))
    # One block here (n rows fit the block budget): the very same products and sums.
    for name in ("weights_", "means_", "covariances_", "precisions_cholesky_"):
        np.testing.assert_array_equal(getattr(fused, name), getattr(dense, name))
    assert fused.lower_bound_ == dense.lower_bound_


def test_e_step_result_only_offers_its_row_argmax():
    Z, weights, means, prec = _planted(n=50, K=3)
    step = _mixture.e_step(Z, _mixture.density(weights, means, prec))
    with pytest.raises(ValueError, match="axis=1"):
        step.argmax(axis=0)
    # fit_predict takes np.argmax of the last E step: the labels predict gives.
    gmm = _mixture.VectorisedGaussianMixture(n_components=3, random_state=0)
    np.testing.assert_array_equal(gmm.fit_predict(Z), gmm.predict(Z))


def test_chunked_row_scan_equals_the_plain_loop():
    # _row_candidates reads a row in chunks of eight; the log-normaliser and the mixing
    # of the local maps must give the numbers of the plain running-maximum loops.
    import numba

    from local_procrustes.local import _kernels

    @numba.njit
    def plain_top(log_p, i):
        top = -np.inf
        for k in range(log_p.shape[1]):
            if log_p[i, k] > top:
                top = log_p[i, k]
        return top

    @numba.njit
    def plain_log_normaliser(log_p):
        n, K = log_p.shape
        out = np.empty(n)
        for i in range(n):
            top = plain_top(log_p, i)
            total = 0.0
            for k in range(K):
                a = log_p[i, k] - top
                if a >= -_kernels.LOG_CUT:
                    total += np.exp(a)
            out[i] = np.log(total) + top
        return out

    @numba.njit
    def plain_mix(X, log_p, coef, intercept, out):
        n, n_s = X.shape
        K, n_t, _ = coef.shape
        for i in range(n):
            top = plain_top(log_p, i)
            total = 0.0
            out[i] = 0.0
            for k in range(K):
                a = log_p[i, k] - top
                if a >= -_kernels.LOG_CUT:
                    w = np.exp(a)
                    total += w
                    for j in range(n_t):
                        acc = intercept[k, j]
                        for s in range(n_s):
                            acc += coef[k, j, s] * X[i, s]
                        out[i, j] += w * acc
            out[i] /= total

    rng = np.random.default_rng(7)
    X = rng.normal(size=(120, 4))
    for K in (2, 7, 8, 9, 17, 64, 351):
        log_p = rng.normal(scale=30.0, size=(120, K))
        log_p[:3] = -1e4
        log_p[3, 0] = np.nan  # NaNs are ignored by the running maximum
        log_p[4, ::2] = -np.inf
        log_p[5, 1::3] = np.nan
        log_p[6] = log_p[6, 0]  # ties
        np.testing.assert_array_equal(_kernels.log_normaliser(log_p), plain_log_normaliser(log_p))
        coef, intercept = rng.normal(size=(K, 3, 4)), rng.normal(size=(K, 3))
        got, want = np.empty((120, 3)), np.empty((120, 3))
        _kernels.mix_local_maps(X, log_p, coef, intercept, got)
        plain_mix(X, log_p, coef, intercept, want)
        np.testing.assert_array_equal(got, want)
