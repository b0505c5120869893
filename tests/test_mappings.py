"""LocalGPMapping and AutoMapping: contract, exact copied columns, persistence, support, choice."""

import numpy as np
import pytest

from local_procrustes import Procrustes
from local_procrustes.io import load
from local_procrustes.mappings import AutoMapping, LocalGPMapping, identical_columns


def _arm_rows(n, seed, lengths):
    """Rows [q1, q2, x, y] of a planar 2-link arm: the same joints commanded to both arms."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi / 2, np.pi / 2, size=(n, 2))
    l1, l2 = lengths
    x = l1 * np.cos(q[:, 0]) + l2 * np.cos(q.sum(1))
    y = l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(1))
    return np.column_stack([q, x, y])


def _pairs(n, seed=0):
    return _arm_rows(n, seed, (0.5, 0.4)), _arm_rows(n, seed, (0.6, 0.3))


def _rmse(P, T):
    return float(np.sqrt(np.mean(np.sum((P - T) ** 2, axis=1))))


def test_identical_columns_detected_and_copied_exactly():
    Xs, Xt = _pairs(150)
    np.testing.assert_array_equal(identical_columns(Xs, Xt), [0, 1, -1, -1])
    Qs, Qt = _pairs(500, seed=1)
    auto = AutoMapping(candidates=("pa", "lpa", "gp_zero"), random_state=0)
    for est in (LocalGPMapping(random_state=0), auto):
        P = est.fit(Xs, Xt).predict(Qs)
        # Copied, not approximated: equal to the last bit (the bar is 1e-9).
        np.testing.assert_array_equal(P[:, :2], Qt[:, :2])
    # Without the copy a GP predicting the target rows directly only approximates them.
    P = LocalGPMapping(base="zero", copy_identical=False, random_state=0).fit(Xs, Xt).predict(Qs)
    assert np.abs(P[:, :2] - Qt[:, :2]).max() > 0


def test_gp_mapping_beats_pa_and_improves_with_n():
    Qs, Qt = _pairs(2000, seed=7)
    pa = _rmse(Procrustes().fit(*_pairs(200)).predict(Qs), Qt)
    errors = [
        _rmse(LocalGPMapping(random_state=0).fit(*_pairs(n)).predict(Qs), Qt) for n in (50, 200)
    ]
    # A smooth 4-D map: a GP on 200 noise-free pairs is orders of magnitude below PA's
    # linear fit (measured ~1e-5 m vs ~3e-2 m); the factors leave wide margins.
    assert errors[1] < pa / 100
    assert errors[1] < errors[0] / 3


def test_local_experts_cover_large_n():
    Xs, Xt = _pairs(900)
    Qs, Qt = _pairs(1000, seed=3)
    single = LocalGPMapping(n_hyper=200, random_state=0).fit(Xs, Xt)
    experts = LocalGPMapping(
        max_exact=200, expert_size=200, overlap=2.0, n_hyper=200, random_state=0
    ).fit(Xs, Xt)
    assert single.centres_.shape[0] == 1
    assert experts.centres_.shape[0] == 9  # ceil(2 * 900 / 200)
    assert experts.expert_index_.shape == (9, 200)
    # Each expert is an exact GP on 200 nearby pairs: still far below PA (~3e-2 m).
    assert _rmse(experts.predict(Qs), Qt) < 1e-3
    assert _rmse(single.predict(Qs), Qt) < 1e-3


@pytest.mark.parametrize("base", ["identity", "procrustes", "zero", "local_procrustes"])
def test_gp_mapping_save_load_round_trip(tmp_path, base):
    Xs, Xt = _pairs(120)
    est = LocalGPMapping(base=base, max_exact=50, expert_size=50, random_state=0).fit(Xs, Xt)
    path = tmp_path / "gp.npz"
    est.save(path)
    for loaded in (LocalGPMapping.load(path), load(path)):
        assert isinstance(loaded, LocalGPMapping)
        Qs, _ = _pairs(300, seed=5)
        np.testing.assert_array_equal(loaded.predict(Qs), est.predict(Qs))
        np.testing.assert_array_equal(loaded.support(Qs).distance, est.support(Qs).distance)
    with np.load(path, allow_pickle=False) as archive:  # the safe format: numbers only
        assert all(archive[k].dtype.kind in "biuf" for k in archive.files)


def test_auto_mapping_save_load_round_trip(tmp_path):
    Xs, Xt = _pairs(100)
    est = AutoMapping(candidates=("pa", "lpa", "gp_identity"), random_state=0).fit(Xs, Xt)
    path = tmp_path / "auto.npz"
    est.save(path)
    loaded = load(path)
    assert isinstance(loaded, AutoMapping) and loaded.best_ == est.best_
    assert loaded.validation_rmse_ == est.validation_rmse_
    Qs, _ = _pairs(200, seed=2)
    np.testing.assert_array_equal(loaded.predict(Qs), est.predict(Qs))


def test_support_flags_rows_far_from_every_pair():
    Xs, Xt = _pairs(200)
    est = LocalGPMapping(random_state=0).fit(Xs, Xt)
    near, _ = _pairs(500, seed=9)
    far = near.copy()
    far[:, :2] += 6.0  # joint angles outside every pair's range by far more than a length scale
    s_near, s_far = est.support(near), est.support(far)
    assert s_far.far.all()
    # The radius is twice the training pairs' 0.99 nearest-neighbour quantile: rows drawn
    # like the pairs are almost never beyond it.
    assert s_near.far.mean() < 0.01
    assert np.all(s_far.log_likelihood < est.support_threshold(0.01))
    assert s_near.log_likelihood.shape == (500,)


def test_auto_picks_the_lowest_validation_error():
    Xs, Xt = _pairs(150)
    est = AutoMapping(candidates=("pa", "lpa", "gp_identity", "gp_zero"), random_state=0)
    est.fit(Xs, Xt)
    assert set(est.validation_rmse_) == {"pa", "lpa", "gp_identity", "gp_zero"}
    allowed = [
        k for k, v in est.validation_max_error_.items() if v <= est.validation_max_error_["pa"]
    ]
    assert est.best_ == min(allowed, key=est.validation_rmse_.get)
    assert est.best_.startswith("gp")  # a smooth map: the GPs win by orders of magnitude
    assert type(est.estimator_).__name__ == "LocalGPMapping"
    # An affine map between the sides: PA is exact and is what the split selects.
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 3))
    S = rng.normal(size=(80, 3))
    lin = AutoMapping(candidates=("pa", "gp_zero"), random_state=0).fit(S, S @ A.T + 1.0)
    assert lin.best_ == "pa" and type(lin.estimator_).__name__ == "Procrustes"
    # PA recovers an exact affine map to rounding: O(1) values, a 3x3 map, errors ~1e-15;
    # 1e-9 leaves room for nothing but a wrong choice (the GP errs by ~5e-4 here).
    assert lin.validation_rmse_["pa"] < 1e-9 < lin.validation_rmse_["gp_zero"]
    S_new = rng.normal(size=(50, 3))
    np.testing.assert_allclose(lin.predict(S_new), S_new @ A.T + 1.0, rtol=0, atol=1e-9)


def test_auto_mapping_bad_input():
    Xs, Xt = _pairs(30)
    with pytest.raises(ValueError, match="unknown mapping"):
        AutoMapping(candidates=("pa", "magic")).fit(Xs, Xt)
    with pytest.raises(TypeError, match="sequence of mapping names"):
        AutoMapping(candidates="pa").fit(Xs, Xt)
    with pytest.raises(ValueError, match="n_splits"):
        AutoMapping(n_splits=1).fit(Xs, Xt)
    with pytest.raises(ValueError, match="same width"):
        LocalGPMapping(base="identity").fit(Xs, Xt[:, :3])
    with pytest.raises(ValueError, match="base"):
        LocalGPMapping(base="cubic").fit(Xs, Xt)
    width = Xs.shape[1]
    # An affine map of `width` columns needs width + 1 pairs: fewer are refused, by number.
    with pytest.raises(ValueError, match=f"needs at least {width + 1} pairs"):
        AutoMapping(random_state=0).fit(Xs[:width], Xt[:width])
    with pytest.raises(ValueError, match=f"needs at least {width + 1} pairs"):
        Procrustes().fit(Xs[:width], Xt[:width])
    est = AutoMapping(random_state=0).fit(Xs[: width + 1], Xt[: width + 1])  # none held out
    assert est.best_ == "pa" and est.n_validation_ == 0


def test_transfer_defaults_to_the_auto_mapping():
    from local_procrustes.transfer import DEFAULT_MAPPING, make_mapping, transfer_and_evaluate

    assert DEFAULT_MAPPING == "auto" and isinstance(make_mapping(), AutoMapping)
    assert isinstance(make_mapping("gp"), LocalGPMapping)
    Zs, Zt = _pairs(60)
    Zs_all, Zt_all = _pairs(200, seed=4)
    _, truth = _pairs(100, seed=6)
    from sklearn.neighbors import KNeighborsRegressor

    result = transfer_and_evaluate(
        "auto",
        Zs_all,
        Zs,
        Zt,
        truth[:, :2],
        truth[:, 2:],
        n_joints=2,
        learner=KNeighborsRegressor(),
        Z_target_true=Zt_all,
    )
    assert result.method == "automapping"
    pa = transfer_and_evaluate(
        "pa",
        Zs_all,
        Zs,
        Zt,
        truth[:, :2],
        truth[:, 2:],
        n_joints=2,
        learner=KNeighborsRegressor(),
        Z_target_true=Zt_all,
    )
    assert result.mapping_rmse < pa.mapping_rmse / 10
    with pytest.raises(ValueError, match="mapping"):
        make_mapping("magic")


def test_auto_support_is_the_chosen_candidates():
    rng = np.random.default_rng(0)
    S = rng.normal(size=(60, 3))
    linear = AutoMapping(candidates=("pa",), random_state=0).fit(S, S @ rng.normal(size=(3, 3)))
    assert not linear.has_support  # PA has no support score
    with pytest.raises(NotImplementedError, match="'pa' has no support score"):
        linear.support(S)
    Xs, Xt = _pairs(100)
    auto = AutoMapping(candidates=("pa", "gp_identity"), random_state=0).fit(Xs, Xt)
    assert auto.best_ == "gp_identity" and auto.has_support
    far = Xs.copy()
    far[:, :2] += 6.0
    assert auto.support(far).far.all()
    assert auto.support_threshold(0.5) == auto.estimator_.support_threshold(0.5)
