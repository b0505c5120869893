"""Algorithm 2 (hierarchical 2-means splits) and the cluster error of eq. 8."""

import warnings

import numpy as np
import pytest
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning

from local_procrustes import Procrustes
from local_procrustes._linalg import group_moments
from local_procrustes.datasets import paired_samples
from local_procrustes.local import _split
from local_procrustes.local._mixture import mean_log_likelihood, mixture_from_labels
from local_procrustes.robots import planar_2link


def arm_pairs(n, seed):
    return paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), n, random_state=seed)


def split(Xs, Xt, c_min, n_min, seed=0):
    return _split.split_clusters(
        Xs,
        Xt,
        c_min=c_min,
        n_min=n_min,
        cluster_error_kind="rmse",
        random_state=np.random.RandomState(seed),
    )


def test_split_respects_n_min_and_c_min():
    Xs, Xt = arm_pairs(400, seed=2)
    assert split(Xs, Xt, np.inf, 9)[1] == 1
    for c_min in (1e-3, 0.0):
        labels, K = split(Xs, Xt, c_min, 9)
        counts = np.bincount(labels, minlength=K)
        assert K > 1 and counts.min() >= 9
    # c_min = 0 splits until n_min stops every cluster: many small clusters
    labels, K = split(Xs, Xt, 0.0, 9)
    assert np.bincount(labels).max() < 0.1 * len(Xs)


def test_an_affine_map_is_never_split():
    # Zero PA error everywhere (up to rounding, ~1e-16): c_min = 1e-9 keeps one cluster.
    rng = np.random.default_rng(0)
    Xs = rng.normal(size=(200, 3))
    Xt = Xs @ rng.normal(size=(3, 3)) + 1.0
    assert split(Xs, Xt, 1e-9, 5)[1] == 1


def test_cluster_error_paper_is_eq_8_literally():
    rng = np.random.default_rng(0)
    Zs = rng.normal(size=(12, 3))
    Zt = np.sin(Zs) + 0.1 * rng.normal(size=(12, 3))
    residual = Procrustes().fit(Zs, Zt).predict(Zs) - Zt
    sum_sq = np.sum(residual**2)
    paper = _split.cluster_error(Zs, Zt, "paper")
    rmse = _split.cluster_error(Zs, Zt, "rmse")
    assert paper == pytest.approx(np.sqrt(sum_sq) / 12, rel=1e-10)
    assert rmse == pytest.approx(np.sqrt(sum_sq / 12), rel=1e-10)
    assert paper == pytest.approx(rmse / np.sqrt(12), rel=1e-12)


@pytest.mark.parametrize("kind", ["rmse", "paper"])
def test_cluster_errors_from_moments_equal_those_from_rows(kind):
    rng = np.random.default_rng(1)
    U = rng.normal(size=(90, 6)) @ rng.normal(size=(6, 6))
    labels = np.repeat(np.arange(3), 30)
    hard = np.eye(3)[labels]
    counts, _, scatters = group_moments(U, hard)
    P_s, P_t = (
        np.linalg.qr(rng.normal(size=(3, 2)))[0].T,
        np.linalg.qr(rng.normal(size=(3, 2)))[0].T,
    )
    errs = _split.cluster_errors_from_moments(
        counts, scatters / counts[:, None, None], P_s, P_t, 1e-12, kind
    )
    for k in range(3):
        rows = U[labels == k]
        ref = _split.cluster_error(rows[:, :3] @ P_s.T, rows[:, 3:] @ P_t.T, kind)
        # The moment form cancels tr(C_tt) against the fitted part: ~1e-13 relative here.
        assert errs[k] == pytest.approx(ref, rel=1e-9)


def test_initial_mixture_keeps_the_best_restart():
    Xs, Xt = arm_pairs(300, seed=3)
    kw = dict(c_min=1e-3, n_min=8, cluster_error_kind="rmse", reg_covar=1e-6)
    best, _ = _split.initial_mixture(Xs, Xs, Xt, n_init=4, rng=np.random.RandomState(0), **kw)
    # Replaying the restarts' seeds: the winner has the highest log-likelihood of all four.
    seeds = np.random.RandomState(0).randint(np.iinfo(np.int32).max, size=5)[:-1]
    scores = []
    for seed in seeds:
        labels, K = _split.split_clusters(
            Xs,
            Xt,
            c_min=1e-3,
            n_min=8,
            cluster_error_kind="rmse",
            random_state=np.random.RandomState(seed),
        )
        scores.append(mean_log_likelihood(Xs, mixture_from_labels(Xs, labels, K, 1e-6)))
    assert mean_log_likelihood(Xs, best) == max(scores)
    assert len(set(np.round(scores, 12))) > 1  # the restarts differ, so the choice matters


def _sklearn_two_means(C, seed, rs=None):
    return KMeans(n_clusters=2, n_init=1, random_state=seed).fit_predict(C)


def test_two_means_labels_are_scikit_learns_kmeans():
    # Algorithm 2's compiled 2-means must cluster exactly as scikit-learn's
    # KMeans(n_clusters=2, n_init=1): the same k-means++ centres from the same
    # seed, the same Lloyd steps and convergence test, hence the same labels.
    rng = np.random.default_rng(0)
    Xs, _ = arm_pairs(600, seed=4)
    datasets = [
        Xs,  # the latent rows Algorithm 2 splits
        Xs[:25],
        rng.normal(size=(300, 5)),  # no cluster structure: many Lloyd steps
        np.repeat(rng.normal(size=(4, 3)), 20, axis=0),  # duplicates, exact ties
    ]
    shared = np.random.RandomState(0)
    for C in datasets:
        for seed in rng.integers(0, np.iinfo(np.int32).max, size=6):
            want = _sklearn_two_means(C, int(seed))
            np.testing.assert_array_equal(_split.two_means(C, int(seed)), want)
            np.testing.assert_array_equal(_split.two_means(C, int(seed), shared), want)


def test_two_means_defers_to_scikit_learn_when_a_cluster_runs_empty():
    C = np.ones((30, 3))  # one distinct point: Lloyd leaves a cluster empty
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        np.testing.assert_array_equal(_split.two_means(C, 5), _sklearn_two_means(C, 5))


def test_split_clusters_unchanged_by_the_compiled_two_means(monkeypatch):
    Xs, Xt = arm_pairs(500, seed=5)
    fast = split(Xs, Xt, 1e-3, 8, seed=2)
    monkeypatch.setattr(_split, "two_means", _sklearn_two_means)
    slow = split(Xs, Xt, 1e-3, 8, seed=2)
    assert fast[1] == slow[1] > 5
    np.testing.assert_array_equal(fast[0], slow[0])


def test_compiled_cluster_error_equals_lapack_lstsq():
    # The Householder QR residual against LAPACK's SVD lstsq on centred rows. Both are
    # backward stable, so they agree to the LS residual's condition number: to first
    # order |dr| / |r| <= c eps n (cond(S) + cond(S)^2 |T - r| / |r|) (Wedin; Higham,
    # Accuracy and Stability, Thm. 20.1). With cond(S) <= 30 and |T| / |r| <= 1e3 here,
    # eps n ... ~ 2e-16 * 400 * 1e6 = 8e-8 bounds it; rtol 1e-7.
    rng = np.random.default_rng(11)
    for _ in range(40):
        n, d, m = int(rng.integers(20, 400)), int(rng.integers(1, 7)), int(rng.integers(1, 7))
        S = rng.normal(size=(n, d)) * rng.uniform(0.1, 3.0, size=d) + rng.normal(scale=5, size=d)
        T = S @ rng.normal(size=(d, m)) + 1e-3 * rng.normal(size=(n, m)) + rng.normal(size=m)
        Sc, Tc = S - S.mean(axis=0), T - T.mean(axis=0)
        r = Tc - Sc @ np.linalg.lstsq(Sc, Tc, rcond=None)[0]
        want = float(np.einsum("ij,ij->", r, r))
        for kind, expect in (("rmse", np.sqrt(want / n)), ("paper", np.sqrt(want) / n)):
            assert _split.cluster_error(S, T, kind) == pytest.approx(expect, rel=1e-7)
    # Few rows (n <= 2 d): LAPACK's lstsq itself. d + 1 rows: the centred rows span the
    # zero-sum vectors, which hold the centred targets, so the fit is exact.
    S, T = rng.normal(size=(4, 3)), rng.normal(size=(4, 2))
    assert _split.cluster_error(S, T, "rmse") == pytest.approx(0.0, abs=1e-12)
