"""Shared-width projections (``_projection.py``) and the mappings fitted through them (issue 7)."""

import numpy as np
import pytest

from local_procrustes import LocalProcrustes, Procrustes, load
from local_procrustes._projection import compose, fit_projection, project
from local_procrustes.experiments.hetero import Config, toy_pairs


def _subspace_pair(n=300, J=3, n_source=6, n_target=4, seed=0):
    """Rows of two widths that are affine images of the same J latent coordinates."""
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(n, J)) * np.array([3.0, 2.0, 1.0])[:J]
    L_s = rng.normal(size=(J, n_source))
    L_t = rng.normal(size=(J, n_target))
    R = rng.normal(size=(J, J))
    c_s, c_t = rng.normal(size=n_source), rng.normal(size=n_target)

    def source(z):
        return z @ L_s + c_s

    def target_of(x):  # the exact relation: recover z from x, map it, embed in the target
        return (x - c_s) @ np.linalg.pinv(L_s) @ R @ L_t + c_t

    return source(Z), target_of(source(Z)), source, target_of, rng


def test_pa_recovers_exact_relation_through_known_subspace():
    Xs, Xt, source, target_of, rng = _subspace_pair()
    pa = Procrustes(shared_dim=3).fit(Xs, Xt)
    Xq = source(rng.normal(size=(50, 3)) * 4)  # new points, also outside the training cloud
    # Exact up to rounding: errors of order eps times the condition of the projections.
    scale = np.abs(Xt).max()
    np.testing.assert_allclose(pa.predict(Xq), target_of(Xq), atol=1e-9 * scale)
    assert pa.A_.shape == (3, 3)
    assert pa.coef_.shape == (4, 6)
    assert pa.shared_projection_source_.components.shape == (3, 6)
    assert pa.shared_projection_target_.components.shape == (3, 4)
    # The rank-3 data have all their variance in the 3 shared directions.
    np.testing.assert_allclose(pa.shared_projection_source_.explained_variance_ratio.sum(), 1.0)


def test_pa_shared_space_drops_off_subspace_noise():
    # Noise along the directions outside the shared subspace is projected out on the source
    # side, so predictions stay on the target subspace (unlike the full rectangular fit).
    Xs, Xt, source, target_of, rng = _subspace_pair(n=400)
    noisy = Xs + 1e-3 * rng.normal(size=Xs.shape)
    shared = Procrustes(shared_dim=3).fit(noisy, Xt)
    Xq = source(rng.normal(size=(200, 3)))
    err = np.sqrt(np.mean((shared.predict(Xq) - target_of(Xq)) ** 2))
    # The noise (1e-3 a coordinate) is far below the data's spread (~1): what reaches the
    # prediction is the in-subspace noise, so the error stays well under 1 % of the spread.
    assert err < 1e-2 * np.std(Xt)


def test_equal_widths_full_shared_dim_matches_plain_pa():
    rng = np.random.default_rng(1)
    Xs = rng.normal(size=(100, 4))
    Xt = np.tanh(Xs) @ rng.normal(size=(4, 4))
    plain = Procrustes().fit(Xs, Xt)
    full = Procrustes(shared_dim=4).fit(Xs, Xt)
    # A full-width PCA is a rotation, which the whitening of PA absorbs.
    np.testing.assert_allclose(full.coef_, plain.coef_, atol=1e-9)
    np.testing.assert_allclose(full.predict(Xs), plain.predict(Xs), atol=1e-9)


def test_projection_is_ignored_without_shared_dim():
    # (That shared_dim=None leaves the numbers of older versions unchanged is
    # tests/test_legacy_models.py's job.)
    rng = np.random.default_rng(2)
    Xs = rng.uniform(-1, 1, size=(200, 3))
    Xt = np.column_stack([Xs[:, 0], np.abs(Xs[:, 1]), Xs[:, 2] ** 2])
    a = LocalProcrustes(c_min=1e-3, n_min=20, random_state=0).fit(Xs, Xt)
    b = LocalProcrustes(c_min=1e-3, n_min=20, random_state=0, projection="local").fit(Xs, Xt)
    assert a.shared_projection_source_ is None and a.local_projection_source_ is None
    assert b.local_projection_source_ is None
    np.testing.assert_array_equal(a.predict(Xs), b.predict(Xs))


def test_compose_matches_step_by_step_projection():
    rng = np.random.default_rng(3)
    Xs, Xt = rng.normal(size=(40, 5)), rng.normal(size=(40, 3))
    src, tgt = fit_projection(Xs, 2), fit_projection(Xt, 2)
    coef, intercept = rng.normal(size=(2, 2)), rng.normal(size=2)
    full_coef, full_intercept = compose(coef, intercept, src, tgt)
    step = tgt.mean + (project(Xs, src.mean, src.components) @ coef.T + intercept) @ tgt.components
    np.testing.assert_allclose(Xs @ full_coef.T + full_intercept, step, atol=1e-12)


def test_fit_projection_with_fewer_rows_than_components_is_orthonormal():
    X = np.random.default_rng(4).normal(size=(2, 5))
    proj = fit_projection(X, 4)
    np.testing.assert_allclose(proj.components @ proj.components.T, np.eye(4), atol=1e-12)


@pytest.fixture(scope="module")
def toy():
    config = Config()
    train = toy_pairs(config, 600, random_state=0)
    test = toy_pairs(config, 400, random_state=1)
    return train, test


@pytest.mark.parametrize("projection", ["global", "local"])
def test_lpa_different_widths_3dof_to_2link(toy, projection, ee_rmse):
    (train, test) = toy
    assert train.Z_source.shape == (600, 6) and train.Z_target.shape == (600, 4)
    assert train.n_candidates == 600 + train.n_unreachable
    lpa = LocalProcrustes(
        shared_dim=4, projection=projection, n_min=12, c_min=1e-3, random_state=0
    ).fit(train.Z_source, train.Z_target)
    pred = lpa.predict(test.Z_source)
    assert pred.shape == test.Z_target.shape
    assert lpa.coef_.shape == (lpa.n_clusters_, 4, 6)
    assert lpa.A_.shape == (lpa.n_clusters_, 4, 4)
    err_x = ee_rmse(pred[:, 2:], test.Z_target[:, 2:])
    pa = Procrustes(shared_dim=4).fit(train.Z_source, train.Z_target)
    err_pa = ee_rmse(pa.predict(test.Z_source)[:, 2:], test.Z_target[:, 2:])
    # The relation is non-linear: local maps must beat one linear map clearly.
    assert lpa.n_clusters_ > 1
    assert err_x < 0.5 * err_pa
    if projection == "local":
        K = lpa.n_clusters_
        assert lpa.local_projection_source_.components.shape == (K, 4, 6)
        assert lpa.local_projection_target_.mean.shape == (K, 4)
    else:
        assert lpa.local_projection_source_ is None


def test_global_and_local_projections_share_the_clusters(toy):
    train, _ = toy
    kw = {"shared_dim": 4, "n_min": 12, "random_state": 3}
    g = LocalProcrustes(projection="global", **kw).fit(train.Z_source, train.Z_target)
    loc = LocalProcrustes(projection="local", **kw).fit(train.Z_source, train.Z_target)
    np.testing.assert_array_equal(g.labels_, loc.labels_)
    np.testing.assert_array_equal(g.gmm_.means_, loc.gmm_.means_)
    assert not np.allclose(g.coef_, loc.coef_)


def _curve(u):
    return (
        np.column_stack([np.cos(u), np.sin(u), np.cos(2 * u), np.sin(2 * u), u / 3]),
        np.column_stack([u**2, np.sin(3 * u), np.ones_like(u)]),
    )


def test_local_projection_keeps_what_one_global_direction_loses():
    # A 1-D curve spanning 5 source and 3 target columns. Globally one direction keeps only
    # part of it; inside each (small) cluster the curve is nearly straight, so a local PCA
    # with J = 1 keeps its tangent and the local maps stay accurate.
    rng = np.random.default_rng(5)
    Xs, Xt = _curve(rng.uniform(0, 2, size=600))
    Xq, Yq = _curve(rng.uniform(0.1, 1.9, size=300))
    errs = {}
    for projection in ("global", "local"):
        lpa = LocalProcrustes(
            shared_dim=1, projection=projection, n_min=20, c_min=1e-4, random_state=0
        ).fit(Xs, Xt)
        errs[projection] = np.sqrt(np.mean((lpa.predict(Xq) - Yq) ** 2))
    assert errs["local"] < 0.1 * errs["global"]


@pytest.mark.parametrize("projection", ["global", "local"])
@pytest.mark.parametrize("latent_dim", [None, 3])
def test_persistence_round_trip(toy, tmp_path, projection, latent_dim):
    train, test = toy
    lpa = LocalProcrustes(
        shared_dim=4, projection=projection, latent_dim=latent_dim, n_min=12, random_state=0
    ).fit(train.Z_source, train.Z_target)
    path = tmp_path / "lpa.npz"
    lpa.save(path)
    back = load(path)
    np.testing.assert_array_equal(back.predict(test.Z_source), lpa.predict(test.Z_source))
    np.testing.assert_array_equal(
        back.score_samples(test.Z_source), lpa.score_samples(test.Z_source)
    )
    assert back.get_params() == lpa.get_params()
    if projection == "local":
        np.testing.assert_array_equal(
            back.local_projection_source_.components, lpa.local_projection_source_.components
        )

    pa = Procrustes(shared_dim=3).fit(train.Z_source, train.Z_target)
    pa.save(tmp_path / "pa.npz")
    pa_back = load(tmp_path / "pa.npz")
    np.testing.assert_array_equal(pa_back.predict(test.Z_source), pa.predict(test.Z_source))
    np.testing.assert_array_equal(
        pa_back.shared_projection_target_.components, pa.shared_projection_target_.components
    )


def test_files_without_shared_space_round_trip(tmp_path):
    rng = np.random.default_rng(6)
    Xs = rng.normal(size=(80, 3))
    lpa = LocalProcrustes(n_min=10, random_state=0).fit(Xs, Xs**2)
    lpa.save(tmp_path / "m.npz")
    back = load(tmp_path / "m.npz")
    assert back.shared_projection_source_ is None
    np.testing.assert_array_equal(back.predict(Xs), lpa.predict(Xs))


@pytest.mark.parametrize("Estimator", [Procrustes, LocalProcrustes])
@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (0, ValueError, "shared_dim"),
        (-2, ValueError, "shared_dim"),
        (5, ValueError, r"min\(n_source, n_target\) = 4"),
        (2.5, TypeError, "shared_dim"),
        ("3", TypeError, "shared_dim"),
    ],
)
def test_bad_shared_dim(Estimator, value, error, match):
    rng = np.random.default_rng(7)
    Xs, Xt = rng.normal(size=(60, 6)), rng.normal(size=(60, 4))
    with pytest.raises(error, match=match):
        Estimator(shared_dim=value).fit(Xs, Xt)


def test_bad_projection_and_latent_dim():
    rng = np.random.default_rng(8)
    Xs, Xt = rng.normal(size=(60, 6)), rng.normal(size=(60, 4))
    with pytest.raises(ValueError, match="projection"):
        LocalProcrustes(shared_dim=3, projection="cluster").fit(Xs, Xt)
    with pytest.raises(ValueError, match=r"latent_dim .* at most shared_dim = 2"):
        LocalProcrustes(shared_dim=2, latent_dim=3).fit(Xs, Xt)
    lpa = LocalProcrustes(shared_dim=3, n_min=10, random_state=0).fit(Xs, Xt)
    with pytest.raises(ValueError, match="6"):
        lpa.predict(Xs[:, :4])
