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
