"""The shared linear algebra: whitening, one Procrustes solver (rows, moments), moments, PCA."""

import numpy as np
import pytest
from sklearn.decomposition import PCA

from local_procrustes._linalg import (
    fit_procrustes,
    group_moments,
    hard_weights,
    merge_moments,
    pca_from_moments,
    pinvh,
    procrustes_from_moments,
    whiten,
)


def test_whitening_whitens_and_inverts():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3)) @ rng.normal(size=(3, 3)) + 4.0
    w = whiten(X, 1e-12)
    S = (X - w.mean) @ w.whitening.T
    # eqs. 1-2: the whitened rows have identity covariance (1/n normalisation).
    np.testing.assert_allclose(S.T @ S / X.shape[0], np.eye(3), atol=1e-10)
    np.testing.assert_allclose(w.dewhitening @ w.whitening, np.eye(3), atol=1e-10)


def test_whitening_floors_a_constant_column():
    X = np.column_stack([np.linspace(0, 1, 20), np.full(20, 0.7)])
    w = whiten(X, 1e-12)
    assert np.all(np.isfinite(w.whitening))
    # The constant direction gets the floor 1e-12 * top: its whitening gain is 1/sqrt of it.
    top = np.var(X[:, 0])
    assert np.abs(w.whitening).max() == pytest.approx(1 / np.sqrt(1e-12 * top), rel=1e-6)


def test_procrustes_from_moments_equals_the_fit_on_rows():
    rng = np.random.default_rng(1)
    Xs = rng.normal(size=(50, 4))
    Xt = Xs @ rng.normal(size=(4, 3)) + rng.normal(scale=0.1, size=(50, 3))
    _, mean, scatter = group_moments(np.hstack([Xs, Xt]), np.ones((50, 1)))
    fit = procrustes_from_moments(mean[0], scatter[0] / 50, 4, 1e-12)
    ref = fit_procrustes(Xs, Xt, 1e-12)
    # Same maths, other order of operations: rounding of a well-conditioned
    # 4x4 problem (cond(Xs) ~ 3), ~1e-14; 1e-10 leaves room for the eigensolver.
    np.testing.assert_allclose(fit.coef, ref.coef, atol=1e-10)
    np.testing.assert_allclose(fit.intercept, ref.intercept, atol=1e-10)


def test_procrustes_from_moments_is_vectorised_over_clusters():
    rng = np.random.default_rng(2)
    U = [rng.normal(size=(30, 5)) @ rng.normal(size=(5, 5)) for _ in range(3)]
    moments = [group_moments(u, np.ones((30, 1))) for u in U]
    means = np.concatenate([m[1] for m in moments])
    covs = np.concatenate([m[2] for m in moments]) / 30
    stacked = procrustes_from_moments(means, covs, 2, 1e-12)
    for k in range(3):
        one = fit_procrustes(U[k][:, :2], U[k][:, 2:], 1e-12)
        np.testing.assert_allclose(stacked.coef[k], one.coef, atol=1e-9)
        np.testing.assert_allclose(stacked.intercept[k], one.intercept, atol=1e-9)


def test_pinvh_of_a_stack_equals_scipy_one_matrix_at_a_time():
    from scipy import linalg

    rng = np.random.default_rng(3)
    B = rng.normal(size=(4, 5, 3))
    a = B @ np.swapaxes(B, 1, 2)  # rank 3 of 5: two zero eigenvalues to cut
    for k in range(4):
        np.testing.assert_allclose(pinvh(a)[k], linalg.pinvh(a[k], rtol=1e-6), atol=1e-10)


def test_moments_merge_exactly_in_any_order():
    rng = np.random.default_rng(0)
    U = rng.normal(size=(60, 3)) * [1, 10, 0.1] + 5.0
    full = group_moments(U, np.ones((60, 1)))
    parts = [group_moments(U[i : i + 20], np.ones((20, 1))) for i in (40, 0, 20)]
    acc = parts[0]
    for part in parts[1:]:
        acc = merge_moments(*acc, *part)
    for a, b in zip(acc, full, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-10)


def test_group_moments_of_hard_groups_are_the_groups_moments():
    rng = np.random.default_rng(4)
    U = rng.normal(size=(40, 2))
    labels = rng.integers(0, 3, size=40)
    mass, mean, scatter = group_moments(U, hard_weights(labels, 3))
    for k in range(3):
        rows = U[labels == k]
        assert mass[k] == rows.shape[0]
        np.testing.assert_allclose(mean[k], rows.mean(axis=0), atol=1e-14)
        centred = rows - rows.mean(axis=0)
        np.testing.assert_allclose(scatter[k], centred.T @ centred, atol=1e-12)


def test_pca_from_moments_matches_scikit_learn():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(80, 4)) @ rng.normal(size=(4, 4)) + 2.0
    mean = X.mean(axis=0)
    fit = pca_from_moments(mean, (X - mean).T @ (X - mean), 80, 2)
    ref = PCA(n_components=2, svd_solver="full").fit(X)
    # Distinct singular values (checked): components agree up to rounding, signs by svd_flip.
    np.testing.assert_allclose(fit.components, ref.components_, atol=1e-10)
    np.testing.assert_allclose(fit.explained_variance, ref.explained_variance_, rtol=1e-10)
    np.testing.assert_allclose(
        fit.explained_variance_ratio, ref.explained_variance_ratio_, rtol=1e-10
    )
    np.testing.assert_allclose(fit.singular_values, ref.singular_values_, rtol=1e-10)
    assert fit.noise_variance == pytest.approx(ref.noise_variance_, rel=1e-10)
