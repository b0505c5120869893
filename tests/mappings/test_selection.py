"""mappings.selection.suggest: which poses to pair next, for every mapping."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.mappings import AutoMapping, LocalGPMapping
from local_procrustes.mappings.selection import gp_posterior_covariance, suggest
from local_procrustes.models.target import TargetModel


def _pairs(n, seed=0, noise=0.0):
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1, 1, size=(n, 2))
    t = np.column_stack([np.sin(2 * s[:, 0]) + s[:, 1] ** 2, s[:, 0] * s[:, 1]])
    return s, t + noise * rng.normal(size=t.shape)


def test_the_covariance_is_the_gp_posterior():
    s, t = _pairs(40, noise=0.05)  # noisy: a well-conditioned kernel, so tight tolerances
    gp = LocalGPMapping(base="zero", copy_identical=False, random_state=0).fit(s, t)
    X = np.random.default_rng(1).uniform(-1.5, 1.5, size=(30, 2))
    C = gp_posterior_covariance(gp, X)
    # The same posterior from scikit-learn, on the GP's standardised inputs.
    S = (s - gp.input_mean_) / gp.input_scale_
    kernel = ConstantKernel(gp.amplitude_, "fixed") * RBF(gp.length_scales_, "fixed")
    ref = GaussianProcessRegressor(kernel, alpha=gp.noise_ + 1e-10 * gp.amplitude_, optimizer=None)
    ref.fit(S, np.zeros(len(S)))
    _, cov = ref.predict((X - gp.input_mean_) / gp.input_scale_, return_cov=True)
    np.testing.assert_allclose(C, cov, atol=1e-9 * gp.amplitude_)


def test_picks_are_distinct_and_leave_the_covered_region():
    s, t = _pairs(30)
    gp = LocalGPMapping(base="zero", copy_identical=False, random_state=0).fit(s, t)
    far = np.random.default_rng(2).uniform(3, 4, size=(40, 2))
    pool = np.vstack([s, far, far])  # the training rows and every new row twice
    idx = suggest(gp, pool, 6, random_state=0)
    assert len(set(idx.tolist())) == 6
    assert np.all(idx >= len(s))  # a training row has no variance left to reduce
    # Diverse: once a row is picked its duplicate is worth nothing, so no row twice.
    assert len({tuple(np.round(pool[i], 12)) for i in idx}) == 6


def test_same_seed_same_picks_and_auto_follows_its_choice():
    s, t = _pairs(40)
    pool = np.random.default_rng(3).uniform(-1.2, 1.2, size=(300, 2))
    auto = AutoMapping(candidates=("gp_zero",), random_state=0).fit(s, t)
    a = suggest(auto, pool, 5, max_candidates=100, random_state=1)
    np.testing.assert_array_equal(a, suggest(auto, pool, 5, max_candidates=100, random_state=1))
    np.testing.assert_array_equal(
        a, suggest(auto.estimator_, pool, 5, max_candidates=100, random_state=1)
    )


def test_lpa_uses_its_own_rule():
    s, t = _pairs(120)
    lpa = LocalProcrustes(random_state=0).fit(s, t)
    pool = np.random.default_rng(4).uniform(-1, 1, size=(200, 2))
    np.testing.assert_array_equal(suggest(lpa, pool, 4), lpa.suggest(4, pool))


def test_pa_picks_the_design_that_determines_it_best():
    s = np.linspace(-1, 1, 11)[:, None]
    pa = Procrustes().fit(s, 2 * s + 1)
    pool = np.linspace(-3, 3, 61)[:, None]
    idx = suggest(pa, pool, 2)
    # An affine map in 1-D: the largest leverage is at an end of the pool, and the
    # D-optimal second pick is the other end.
    assert sorted(pool[idx, 0].tolist()) == [-3.0, 3.0]


def test_a_model_learned_with_a_gp_suggests_inputs():
    s, t = _pairs(30)
    model = TargetModel(random_state=0).fit(s, t)
    pool = np.vstack([s, np.random.default_rng(5).uniform(2, 3, size=(10, 2))])
    assert np.all(suggest(model, pool, 3) >= len(s))


def test_bad_requests_are_named():
    s, t = _pairs(30)
    gp = LocalGPMapping(base="zero", random_state=0).fit(s, t)
    with pytest.raises(ValueError, match="candidates"):
        suggest(gp, np.zeros((10, 3)), 2)
    with pytest.raises(ValueError, match="exceeds the number of candidates"):
        suggest(gp, np.zeros((3, 2)), 4)
    with pytest.raises(ValueError, match="not fitted"):
        suggest(LocalGPMapping(), np.zeros((3, 2)), 1)
    lwpr = TargetModel("lwpr", random_state=0).fit(s, t)
    with pytest.raises(TypeError, match="no predictive uncertainty"):
        suggest(lwpr, s, 2)


def test_a_saved_default_mapping_suggests_as_before(tmp_path):
    from local_procrustes.io import load

    s, t = _pairs(40)
    auto = AutoMapping(random_state=0).fit(s, t)
    auto.save(tmp_path / "auto.npz")
    pool = np.random.default_rng(6).uniform(-1.2, 1.2, size=(200, 2))
    np.testing.assert_array_equal(
        suggest(load(tmp_path / "auto.npz"), pool, 4), suggest(auto, pool, 4)
    )


# -- the calibrated chain (ChainMapping): I-optimal picks on the linearised calibration ---------
@pytest.fixture(scope="module")
def noisy_chain():
    """UR5 -> UR10 (same commands), 20 training pairs with 0.5 mm noise, a pool of 400 rows."""
    from local_procrustes.mappings import ChainMapping
    from local_procrustes.robots import load_description

    ur5, ur10 = load_description("ur5"), load_description("ur10")
    q = np.random.default_rng(10).uniform(-np.pi / 2, np.pi / 2, (420, 6))
    Xs, Xt = np.column_stack([q, ur5.fk(q)]), np.column_stack([q, ur10.fk(q)])
    Xt[:, 6:] += 5e-4 * np.random.default_rng(11).normal(size=(len(q), 3))
    return ChainMapping("ur5").fit(Xs[:20], Xt[:20]), Xs[20:], Xt[20:]


def _integrated_variance(G_train, G_pool, idx):
    """``tr(S M⁻¹)`` by a direct inverse, M the information of the training rows and `idx`."""
    G = np.concatenate([G_train, G_pool[idx]])
    M = np.einsum("nkr,nks->rs", G, G)
    S = np.einsum("pkr,pks->rs", G_pool, G_pool) / len(G_pool)
    return float(np.trace(np.linalg.solve(M, S)))


def test_chain_picks_are_deterministic_distinct_and_in_the_pool(noisy_chain):
    chain, pool, _ = noisy_chain
    idx = suggest(chain, pool, 15)
    np.testing.assert_array_equal(idx, suggest(chain, pool, 15))
    assert idx.dtype.kind == "i" and len(set(idx.tolist())) == 15
    assert idx.min() >= 0 and idx.max() < len(pool)
    # A subsampled pool: the picks are rows of the subsample, in the caller's indexing.
    small = suggest(chain, pool, 5, max_candidates=50, random_state=3)
    sub = np.random.RandomState(3).permutation(len(pool))[:50]  # suggest's subsample
    assert set(small.tolist()) <= set(sub.tolist())
    # A chain has no seed of its own: without random_state the subsample is seed 0's, so
    # the same pool gives the same picks (lpa suggest passes none).
    unseeded = suggest(chain, pool, 5, max_candidates=50)
    np.testing.assert_array_equal(unseeded, suggest(chain, pool, 5, max_candidates=50))
    np.testing.assert_array_equal(
        unseeded, suggest(chain, pool, 5, max_candidates=50, random_state=0)
    )


def test_woodbury_greedy_matches_the_direct_inverse():
    from local_procrustes.mappings.selection import _linear_design

    rng = np.random.default_rng(0)
    G = rng.normal(size=(80, 3, 7)) * rng.uniform(0.2, 2.0, size=(80, 1, 1))
    M0 = np.einsum("nkr,nks->rs", G[:3], G[:3]) + 0.1 * np.eye(7)
    S = np.einsum("pkr,pks->rs", G, G) / len(G)
    for criterion in ("i", "d"):
        M, expected = M0.copy(), []
        for _ in range(10):  # brute force: every candidate's criterion by a fresh inverse
            value = [
                np.trace(np.linalg.solve(M + G[j].T @ G[j], S))
                if criterion == "i"
                else -np.linalg.slogdet(M + G[j].T @ G[j])[1]
                for j in range(len(G))
            ]
            j = int(np.argmin(np.where(np.isin(np.arange(len(G)), expected), np.inf, value)))
            expected.append(j)
            M += G[j].T @ G[j]
        got = _linear_design(G, np.linalg.inv(M0), 10, criterion)
        np.testing.assert_array_equal(got, expected)


def test_chain_active_batch_has_less_variance_than_random_batches(noisy_chain):
    from local_procrustes.mappings.selection import chain_free_jacobians

    chain, pool, _ = noisy_chain
    G_train, G_pool = chain_free_jacobians(chain, pool)
    assert G_train.shape == (20, 3, chain.rank_) and G_pool.shape == (len(pool), 3, chain.rank_)
    active = _integrated_variance(G_train, G_pool, suggest(chain, pool, 30))
    rng = np.random.default_rng(0)
    random = [
        _integrated_variance(G_train, G_pool, rng.permutation(len(pool))[:30]) for _ in range(20)
    ]
    # Each greedy pick lowers the pool's variance most; the batch beats every random one by a
    # margin (measured: 0.448 against 0.568-0.679, median 0.616, over the 20 random batches).
    assert active < 0.9 * min(random)


def test_i_optimal_follows_the_pool_where_d_optimal_does_not():
    """Cannot pass trivially: the pool's density, not the leverage alone, guides the I rule."""
    from local_procrustes.mappings.selection import _linear_design

    # Two parameters, one observation a row, the training rows know both equally (M = I).
    # 99 pool rows see parameter 0 (unit size), one row sees parameter 1 with 3x the size.
    # D-optimality takes the large row first (det gain log 10 against log 2); the pool's
    # integrated variance sits on parameter 0 (S = diag(0.99, 0.09)), so the I rule's
    # two picks are rows of parameter 0 (gains 0.495 and 0.165 against 0.081).
    G = np.vstack([np.tile([1.0, 0.0], (99, 1)), [[0.0, 3.0]]])[:, None, :]
    A = np.eye(2)
    assert _linear_design(G, A, 2, "d")[0] == 99
    assert 99 not in _linear_design(G, A, 2, "i").tolist()


def test_auto_and_a_saved_chain_follow_the_chain_rule(noisy_chain, tmp_path):
    from local_procrustes.io import load
    from local_procrustes.mappings.selection import chain_design

    chain, pool, targets = noisy_chain
    expected = chain_design(chain, pool, 6)
    np.testing.assert_array_equal(suggest(chain, pool, 6), expected)
    chain.save(tmp_path / "chain.npz")
    np.testing.assert_array_equal(suggest(load(tmp_path / "chain.npz"), pool, 6), expected)
    auto = AutoMapping(candidates=("chain",), source_chain="ur5", random_state=0)
    auto.fit(pool[:30], targets[:30])
    assert auto.best_ == "chain"
    np.testing.assert_array_equal(suggest(auto, pool, 4), suggest(auto.estimator_, pool, 4))


def test_a_chain_with_gp_correction_adds_the_gps_variance(noisy_chain):
    from local_procrustes.mappings import ChainMapping
    from local_procrustes.mappings.selection import _linear_design, chain_free_jacobians

    _, pool, targets = noisy_chain
    both = ChainMapping("ur5", correction="gp", random_state=0).fit(pool[:20], targets[:20])
    idx = suggest(both, pool, 8)
    assert len(set(idx.tolist())) == 8 and idx.max() < len(pool)
    # Without the GP's share (weight 0) the rule is the chain's alone.
    G_train, G = chain_free_jacobians(both, pool)
    A = np.linalg.inv(np.einsum("nkr,nks->rs", G_train, G_train))
    alone = _linear_design(G, A, 8, "i")
    C = np.eye(len(pool))
    np.testing.assert_array_equal(_linear_design(G, A, 8, "i", C, 1.0, (1.0, 0.0)), alone)


def test_calibration_jacobian_is_the_derivative_of_the_fitted_positions():
    from local_procrustes.mappings import ChainMapping
    from local_procrustes.mappings.selection import chain_calibration_jacobian
    from local_procrustes.robots import load_description
    from local_procrustes.robots.compliance import gravity_loads

    ur5, ur10 = load_description("ur5"), load_description("ur10")
    q = np.random.default_rng(21).uniform(-np.pi / 2, np.pi / 2, (32, 6))
    Xs, Xt = np.column_stack([q, ur5.fk(q)])[:25], np.column_stack([q, ur10.fk(q)])[:25]
    Xs_new = np.column_stack([q, ur5.fk(q)])[25:]
    q, eps = Xs_new[:, :6], 1e-6
    rigid = ChainMapping("ur5").fit(Xs, Xt)
    J = chain_calibration_jacobian(rigid, Xs_new)
    assert J.shape == (7, 3, rigid.n_parameters_)
    assert chain_calibration_jacobian(rigid).shape == (25, 3, rigid.n_parameters_)  # training rows
    base = rigid.model_.fk(q)
    for i in (0, 5, 13, rigid.n_parameters_ - 1):  # a tilt, a shift, another joint, the tip
        step = np.zeros(rigid.n_parameters_)
        step[i] = eps
        np.testing.assert_allclose(
            (rigid.model_.moved(step).fk(q) - base) / eps, J[:, :, i], atol=1e-5
        )
    elastic = ChainMapping("ur5", compliance="gravity").fit(Xs, Xt)
    J = chain_calibration_jacobian(elastic, Xs_new)
    assert J.shape == (7, 3, elastic.n_parameters_) == (7, 3, 27 + 6)
    # A compliance column is metres per unit of c_i times the training rows' largest RMS load.
    scale = np.sqrt(np.mean(gravity_loads("ur5", Xs[:, :6]) ** 2, axis=0)).max()
    loads = gravity_loads("ur5", q)
    for i in (1, 2):
        c = elastic.compliance_.copy()
        c[i] += eps / scale
        moved = elastic.model_.fk(q + loads * c)
        fitted = elastic.model_.fk(q + loads * elastic.compliance_)
        np.testing.assert_allclose((moved - fitted) / eps, J[:, :, 27 + i], atol=1e-5)
