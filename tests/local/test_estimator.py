"""LocalProcrustes as a whole: Algorithm 1, prediction (eqs. 9-10), parameters and input checks."""

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.datasets import paired_samples
from local_procrustes.local import _mixture, _split
from local_procrustes.robots import planar_2link

# The paper's 2-link pair (Sec. IV-A): links 0.3/0.25 m -> 0.6/0.2 m; rows [theta1, theta2, x, y].
SOURCE, TARGET = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)


def arm_pairs(n, seed=0):
    return paired_samples(SOURCE, TARGET, n, random_state=seed)


@pytest.fixture(scope="module")
def fitted():
    Xs, Xt = arm_pairs(300, seed=1)
    model = LocalProcrustes(latent_dim=3, n_min=7, c_min=1e-3, random_state=0).fit(Xs, Xt)
    return model, Xs, Xt


# -- equivalences -------------------------------------------------------------
def test_infinite_c_min_is_procrustes():
    Xs, Xt = arm_pairs(200)
    lpa = LocalProcrustes(latent_dim=3, c_min=np.inf, random_state=0).fit(Xs, Xt)
    pa = Procrustes().fit(Xs, Xt)
    assert lpa.n_clusters_ == 1
    Xq, _ = arm_pairs(500, seed=7)
    np.testing.assert_allclose(lpa.predict(Xq), pa.predict(Xq), rtol=0, atol=1e-10)
    np.testing.assert_allclose(lpa.coef_[0], pa.coef_, atol=1e-12)


def test_recovers_well_separated_affine_pieces():
    # Two affine maps on source blobs 6 apart: far from the gap every query
    # must be mapped by its own piece up to rounding, whatever K LPA finds.
    rng = np.random.default_rng(3)
    n = 300
    centres = np.array([[-4.0, 0.0], [4.0, 0.0]])
    piece = rng.integers(0, 2, size=n)
    Xs = centres[piece] + rng.uniform(-1, 1, size=(n, 2))
    maps = [
        (np.array([[2.0, 0.5], [-0.3, 1.0]]), np.array([1.0, -2.0])),
        (np.array([[0.0, -1.0], [1.5, 0.2]]), np.array([-3.0, 0.5])),
    ]

    def truth(X, p):
        return np.stack([maps[k][0] @ x + maps[k][1] for x, k in zip(X, p, strict=True)])

    Xt = truth(Xs, piece)
    lpa = LocalProcrustes(c_min=1e-8, n_min=10, random_state=0).fit(Xs, Xt)
    assert lpa.n_clusters_ >= 2
    q_piece = rng.integers(0, 2, size=200)
    Xq = centres[q_piece] + rng.uniform(-0.5, 0.5, size=(200, 2))
    np.testing.assert_allclose(lpa.predict(Xq), truth(Xq, q_piece), atol=1e-8)


def test_beats_pa_on_the_arm(fitted, ee_rmse):
    model, Xs, Xt = fitted
    Xq, Yq = arm_pairs(2000, seed=9)
    err_lpa = ee_rmse(model.predict(Xq)[:, 2:], Yq[:, 2:])
    err_pa = ee_rmse(Procrustes().fit(Xs, Xt).predict(Xq)[:, 2:], Yq[:, 2:])
    assert model.n_clusters_ > 1
    # BENCHMARKS.md, "Mapping": on this pair LPA's error is a fraction of PA's
    # (N = 100: 8.6 vs 27.3 mm; N = 800: 0.63 vs 26.9 mm).
    assert err_lpa < 0.5 * err_pa


def test_predict_is_eq_10(fitted):
    model, _, _ = fitted
    Xq, _ = arm_pairs(50, seed=4)
    gamma = model.responsibilities(Xq)
    local = np.einsum("kts,ns->nkt", model.coef_, Xq) + model.intercept_
    np.testing.assert_allclose(model.predict(Xq), np.einsum("nk,nkt->nt", gamma, local), atol=1e-12)
    # each local map is B_t⁻¹ A B_s (z − ω_s) + ω_t (eq. 10)
    k = 0
    z = Xq[0]
    composed = (
        model.dewhitening_target_[k]
        @ model.A_[k]
        @ model.whitening_source_[k]
        @ (z - model.means_source_[k])
        + model.means_target_[k]
    )
    np.testing.assert_allclose(model.coef_[k] @ z + model.intercept_[k], composed, atol=1e-12)


# -- Algorithm 2 and the fitted attributes -------------------------------------
def test_fitted_attributes(fitted):
    model, Xs, Xt = fitted
    K = model.n_clusters_
    assert model.labels_.shape == (Xs.shape[0],)
    assert set(np.unique(model.labels_)) == set(range(K))
    assert np.bincount(model.labels_).min() >= 7  # no component below n_min
    shapes = {
        "coef_": (K, 4, 4),
        "intercept_": (K, 4),
        "means_source_": (K, 4),
        "whitening_source_": (K, 4, 4),
        "means_target_": (K, 4),
        "whitening_target_": (K, 4, 4),
        "A_": (K, 4, 4),
        "cluster_errors_": (K,),
    }
    for name, shape in shapes.items():
        assert getattr(model, name).shape == shape, name
    assert model.gmm_.means_.shape == (K, 3)
    assert model.pca_.n_components_ == 3 and model.pca_target_.n_components_ == 3
    assert model.n_features_in_ == 4 and model.n_targets_ == 4
    np.testing.assert_allclose(model.gmm_.weights_.sum(), 1.0)
    # labels_ is the hard assignment of Sec. III-A: each pair's most responsible component.
    np.testing.assert_array_equal(model.labels_, model.responsibilities(Xs).argmax(axis=1))
    # cluster_errors_ is eq. 8 of every final cluster, in the latent spaces.
    Zs, Zt = model.pca_.transform(Xs), model.pca_target_.transform(Xt)
    for k in range(K):
        idx = model.labels_ == k
        assert model.cluster_errors_[k] == pytest.approx(
            _split.cluster_error(Zs[idx], Zt[idx], "rmse"), rel=1e-12
        )


def test_paper_error_splits_less_and_is_recorded():
    Xs, Xt = arm_pairs(300, seed=1)
    kw = dict(latent_dim=3, n_min=7, random_state=0)
    rmse = LocalProcrustes(cluster_error="rmse", **kw).fit(Xs, Xt)
    paper = LocalProcrustes(cluster_error="paper", **kw).fit(Xs, Xt)
    assert paper.n_clusters_ < rmse.n_clusters_
    Zs, Zt = paper.pca_.transform(Xs), paper.pca_target_.transform(Xt)
    k = 0
    idx = paper.labels_ == k
    assert paper.cluster_errors_[k] == pytest.approx(
        _split.cluster_error(Zs[idx], Zt[idx], "paper"), rel=1e-12
    )


def test_same_random_state_same_model():
    Xs, Xt = arm_pairs(250, seed=3)
    Xq, _ = arm_pairs(100, seed=8)
    a = LocalProcrustes(latent_dim=3, n_min=7, random_state=42).fit(Xs, Xt)
    b = LocalProcrustes(latent_dim=3, n_min=7, random_state=42).fit(Xs, Xt)
    assert a.n_clusters_ == b.n_clusters_
    np.testing.assert_array_equal(a.labels_, b.labels_)
    np.testing.assert_array_equal(a.coef_, b.coef_)
    np.testing.assert_array_equal(a.gmm_.means_, b.gmm_.means_)
    np.testing.assert_array_equal(a.predict(Xq), b.predict(Xq))
    # ... and the seed matters: another one splits differently (so the equality above is
    # not that of a deterministic algorithm that ignores random_state).
    c = LocalProcrustes(latent_dim=3, n_min=7, random_state=43).fit(Xs, Xt)
    assert c.n_clusters_ != a.n_clusters_ or not np.array_equal(c.labels_, a.labels_)


def test_drops_components_without_enough_points(monkeypatch):
    # Force a start with one component on a single point: EM leaves it
    # (almost) empty, so it must be dropped and the weights renormalised.
    Xs, Xt = arm_pairs(200, seed=4)
    real_split = _split.split_clusters

    def split_with_a_tiny_cluster(Zs, Zt, **kw):
        labels, K = real_split(Zs, Zt, **kw)
        labels = labels.copy()
        labels[0] = K
        return labels, K + 1

    monkeypatch.setattr(_split, "split_clusters", split_with_a_tiny_cluster)
    model = LocalProcrustes(latent_dim=3, n_min=7, n_init=1, random_state=0).fit(Xs, Xt)
    assert model.n_dropped_components_ >= 1
    assert model.gmm_.weights_.shape == (model.n_clusters_,)
    np.testing.assert_allclose(model.gmm_.weights_.sum(), 1.0)
    assert np.bincount(model.labels_).min() >= 7


# -- prediction ------------------------------------------------------------------
def test_n_components_predict(fitted):
    model, Xs, Xt = fitted
    Xq, _ = arm_pairs(100, seed=6)
    M = 2
    top = LocalProcrustes(**{**model.get_params(), "n_components_predict": M}).fit(Xs, Xt)
    gamma = top.responsibilities(Xq)
    assert np.all(np.count_nonzero(gamma, axis=1) <= M)
    np.testing.assert_allclose(gamma.sum(axis=1), 1.0)
    full = model.responsibilities(Xq)
    # the kept components are each row's M most responsible ones, renormalised
    best = np.argsort(-full, axis=1)[:, :M]
    kept = np.take_along_axis(full, best, axis=1)
    np.testing.assert_allclose(
        np.take_along_axis(gamma, best, axis=1), kept / kept.sum(1, keepdims=True), atol=1e-12
    )
    local = np.einsum("kts,ns->nkt", top.coef_, Xq) + top.intercept_
    np.testing.assert_allclose(top.predict(Xq), np.einsum("nk,nkt->nt", gamma, local), atol=1e-12)
    # M >= K is the same as using all components
    many = LocalProcrustes(**{**model.get_params(), "n_components_predict": 10_000}).fit(Xs, Xt)
    np.testing.assert_array_equal(many.predict(Xq), model.predict(Xq))


def test_prediction_blocks_do_not_change_results(fitted, monkeypatch):
    model, _, _ = fitted
    Xq, _ = arm_pairs(1000, seed=11)
    expected = model.predict(Xq)
    monkeypatch.setattr(_mixture, "BLOCK_BYTES", 4096)
    np.testing.assert_allclose(model.predict(Xq), expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        model.score_samples(Xq[:50]), model.score_samples(Xq)[:50], rtol=1e-14
    )


def test_prediction_memory_is_bounded(fitted):
    import tracemalloc

    model, _, _ = fitted
    Xq, _ = arm_pairs(200_000, seed=12)
    model.predict(Xq[:10])
    tracemalloc.start()
    out = model.predict(Xq)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < out.nbytes + 3 * _mixture.BLOCK_BYTES


def test_one_dimensional_and_rectangular_targets():
    Xs, Xt = arm_pairs(200, seed=2)
    one = LocalProcrustes(latent_dim=1, n_min=7, random_state=0).fit(Xs, Xt[:, 2])
    pred = one.predict(Xs[:5])
    assert pred.shape == (5,)
    assert one.coef_.shape == (one.n_clusters_, 1, 4)
    rect = LocalProcrustes(latent_dim=2, n_min=7, random_state=0).fit(Xs, Xt[:, 2:])
    assert rect.predict(Xs[:5]).shape == (5, 2)
    assert rect.pca_target_.components_.shape == (2, 2)


def test_no_latent_space_clusters_in_original_space():
    Xs, Xt = arm_pairs(200, seed=2)
    model = LocalProcrustes(n_min=8, random_state=0).fit(Xs, Xt)
    assert model.pca_ is None and model.pca_target_ is None
    assert model.gmm_.means_.shape == (model.n_clusters_, 4)


# -- bad input (issue section 5) -----------------------------------------------------
GOOD_S, GOOD_T = arm_pairs(60)


@pytest.mark.parametrize("estimator", [Procrustes(), LocalProcrustes(random_state=0)])
@pytest.mark.parametrize(
    ("Xs", "Xt", "error", "match"),
    [
        (GOOD_S, GOOD_T[:-1], ValueError, "row-paired"),
        (np.where(GOOD_S == GOOD_S[0, 0], np.nan, GOOD_S), GOOD_T, ValueError, "NaN"),
        (GOOD_S, np.where(GOOD_T == GOOD_T[0, 0], np.inf, GOOD_T), ValueError, "infinity"),
        (GOOD_S[:, 0], GOOD_T, ValueError, "2-D"),
        (GOOD_S[:, :, None], GOOD_T, ValueError, "2-D"),
        ([["a", "b"], ["c", "d"]], np.zeros((2, 2)), TypeError, "numbers"),
        (GOOD_S[:1], GOOD_T[:1], ValueError, "sample"),
        (GOOD_S, None, ValueError, "requires y"),
    ],
)
def test_bad_fit_input(estimator, Xs, Xt, error, match):
    with pytest.raises(error, match=match):
        estimator.fit(Xs, Xt)


def test_fewer_rows_than_n_min():
    with pytest.raises(ValueError, match="at least n_min = 10"):
        LocalProcrustes(n_min=10).fit(GOOD_S[:6], GOOD_T[:6])
    with pytest.raises(ValueError, match="at least n_min = 4"):  # default: the width
        LocalProcrustes().fit(GOOD_S[:3], GOOD_T[:3])


@pytest.mark.parametrize(
    ("params", "error", "match"),
    [
        ({"c_min": -1.0}, ValueError, "c_min must be >= 0"),
        ({"c_min": np.nan}, ValueError, "c_min"),
        ({"c_min": "small"}, TypeError, "c_min"),
        ({"n_min": 3}, ValueError, "n_min must be at least the width"),
        ({"n_min": 0}, ValueError, "n_min must be >= 1"),
        ({"n_min": 7.5}, TypeError, "n_min must be an integer"),
        ({"latent_dim": 5}, ValueError, r"latent_dim must be between 1 and min\(n_source"),
        ({"latent_dim": 0}, ValueError, "latent_dim must be >= 1"),
        ({"n_init": 0}, ValueError, "n_init must be >= 1"),
        ({"cluster_error": "mae"}, ValueError, "cluster_error must be one of"),
        ({"n_components_predict": 0}, ValueError, "n_components_predict"),
        ({"reg": 0.0}, ValueError, "reg must be > 0"),
        ({"reg_covar": -1e-3}, ValueError, "reg_covar"),
        ({"max_iter": -1}, ValueError, "max_iter"),
        ({"tol": -1.0}, ValueError, "tol"),
        ({"shrinkage": -1.0}, ValueError, "shrinkage must be >= 0"),
        ({"shrinkage": np.inf}, ValueError, "shrinkage must be finite"),
        ({"shrinkage": np.nan}, ValueError, "shrinkage must be finite"),
        ({"shrinkage": "cv"}, TypeError, "shrinkage must be a real number"),
    ],
)
def test_bad_parameters(params, error, match):
    with pytest.raises(error, match=match):
        LocalProcrustes(**params).fit(GOOD_S, GOOD_T)


@pytest.mark.parametrize("estimator", [Procrustes(), LocalProcrustes(random_state=0)])
def test_predict_before_fit_and_wrong_width(estimator):
    for method in ("predict", "score_samples", "responsibilities"):
        if hasattr(estimator, method):
            with pytest.raises(NotFittedError):
                getattr(estimator, method)(GOOD_S)
    estimator.fit(GOOD_S, GOOD_T)
    for method in ("predict", "score_samples", "responsibilities"):
        if hasattr(estimator, method):
            with pytest.raises(ValueError, match=r"X has 3 features, but \w+ is expecting 4"):
                getattr(estimator, method)(GOOD_S[:, :3])
            with pytest.raises(ValueError, match="NaN"):
                getattr(estimator, method)(np.full((2, 4), np.nan))
            with pytest.raises(ValueError, match="2-D"):
                getattr(estimator, method)(GOOD_S[0])


def test_demo_runs(capsys):
    from local_procrustes.cli import main

    assert main(["demo", "--n-train", "100"]) == 0
    out = capsys.readouterr().out
    assert "LPA" in out and "PA" in out and "K =" in out


# -- shrinkage of the local maps towards the global PA (variant (c) of the baselines study) ------
def test_a_vanishing_shrinkage_is_plain_lpa_bit_for_bit(fitted):
    # tau = 1e-300 runs the blend with w_k = N_k / (N_k + 1e-300) = 1 exactly in
    # float64, so the blended maps must be LPA's own, bit for bit.
    model, Xs, Xt = fitted
    assert model.shrinkage == 0.0  # the default: plain LPA
    same = LocalProcrustes(**{**model.get_params(), "shrinkage": 1e-300}).fit(Xs, Xt)
    for name in ("coef_", "intercept_", "A_", "whitening_source_", "labels_"):
        np.testing.assert_array_equal(getattr(same, name), getattr(model, name))
    Xq, _ = arm_pairs(200, seed=8)
    np.testing.assert_array_equal(same.predict(Xq), model.predict(Xq))


def test_shrinkage_blends_every_map_towards_the_global_pa(fitted):
    model, Xs, Xt = fitted
    tau = 7.0
    shrunk = LocalProcrustes(**{**model.get_params(), "shrinkage": tau}).fit(Xs, Xt)
    pa = Procrustes().fit(Xs, Xt)
    # The clustering is untouched; map k is w_k LPA_k + (1 - w_k) PA, w_k = N_k / (N_k + tau).
    np.testing.assert_array_equal(shrunk.labels_, model.labels_)
    counts = np.bincount(model.labels_, minlength=model.n_clusters_)
    w = counts / (counts + tau)
    coef = w[:, None, None] * model.coef_ + (1 - w)[:, None, None] * pa.coef_[None]
    intercept = w[:, None] * model.intercept_ + (1 - w)[:, None] * pa.intercept_[None]
    np.testing.assert_allclose(shrunk.coef_, coef, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shrunk.intercept_, intercept, rtol=0, atol=1e-12)
    # A huge pseudo-count leaves the global PA (weights ~1e-13) up to rounding.
    huge = LocalProcrustes(**{**model.get_params(), "shrinkage": 1e15}).fit(Xs, Xt)
    Xq, _ = arm_pairs(200, seed=8)
    np.testing.assert_allclose(huge.predict(Xq), pa.predict(Xq), rtol=0, atol=1e-9)


def test_shrinkage_is_saved_and_refuses_partial_fit(fitted, tmp_path):
    from local_procrustes import load

    model, Xs, Xt = fitted
    shrunk = LocalProcrustes(**{**model.get_params(), "shrinkage": 7.0}).fit(Xs, Xt)
    path = tmp_path / "shrunk.npz"
    shrunk.save(path)
    loaded = load(path)
    assert loaded.shrinkage == 7.0
    Xq, _ = arm_pairs(100, seed=9)
    np.testing.assert_array_equal(loaded.predict(Xq), shrunk.predict(Xq))
    with pytest.raises(ValueError, match="partial_fit does not support shrinkage > 0"):
        shrunk.partial_fit(Xs[:20], Xt[:20])


def test_shrinkage_with_a_shared_space():
    # The blend acts on coef_/intercept_, which map the original rows in every mode.
    rng = np.random.default_rng(0)
    Xs = rng.uniform(-1, 1, size=(200, 3))
    Xt = np.column_stack([Xs[:, 0], np.abs(Xs[:, 1]), Xs[:, 2] ** 2, 0.5 * Xs[:, 0] + Xs[:, 1]])
    opts = {"shared_dim": 3, "c_min": 1e-6, "n_min": 10, "random_state": 0, "shrinkage": 1e15}
    model = LocalProcrustes(**opts).fit(Xs, Xt)
    assert model.n_clusters_ > 1
    pa = Procrustes().fit(Xs, Xt)
    np.testing.assert_allclose(model.predict(Xs), pa.predict(Xs), rtol=0, atol=1e-9)
