"""Tests of LWPR: accuracy on the reference tasks, online use, determinism, bad input, files."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from local_procrustes import load
from local_procrustes.models import LWPR, _lwpr_core

# --------------------------------------------------------------------- data


def two_link_joints(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.c_[rng.uniform(0, np.pi / 2, n), rng.uniform(0, np.pi, n)]


def cross(X: np.ndarray) -> np.ndarray:
    """The 'cross' function of the LWPR paper on [-1, 1]²."""
    x1, x2 = X[:, 0], X[:, 1]
    return np.maximum.reduce(
        [np.exp(-10 * x1**2), np.exp(-50 * x2**2), 1.25 * np.exp(-5 * (x1**2 + x2**2))]
    )


@pytest.fixture(scope="session")
def rmse_mm(ee_rmse):
    """End-effector RMSE in millimetres."""
    return lambda P, Y: 1e3 * ee_rmse(P, Y)


@pytest.fixture(scope="module")
def arm_data(two_link_fk):
    """10 000 training and 10 000 test points of the paper's target 2-link arm (0.6/0.2 m)."""
    rng = np.random.default_rng(0)
    X = two_link_joints(rng, 10_000)
    Xt = two_link_joints(rng, 10_000)
    return X, two_link_fk(X, 0.6, 0.2), Xt, two_link_fk(Xt, 0.6, 0.2)


@pytest.fixture(scope="module")
def small_model(arm_data):
    X, Y, _, _ = arm_data
    return LWPR(n_epochs=2, random_state=0).fit(X[:2000], Y[:2000])


# ----------------------------------------------------------------- accuracy


def test_cross_function_nmse_in_reference_range():
    # Reference (C library, mean over seeds; ../shared/reference/lwpr.md, "Accuracy"):
    # nMSE 0.035 ± 0.006 with ~40 RFs.
    # One seed of ours: well inside 0.035 + 4σ; the RF count within ±50 %.
    rng = np.random.default_rng(1)
    X = rng.uniform(-1, 1, (500, 2))
    y = cross(X) + 0.1 * rng.standard_normal(500)
    g = np.linspace(-1, 1, 41)
    grid = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    model = LWPR(
        init_D=25.0, init_alpha=250.0, w_gen=0.2, diag_only=False, meta=True, random_state=1
    ).fit(X, y)
    pred, conf = model.predict(grid, return_conf=True)
    nmse = np.mean((pred - cross(grid)) ** 2) / np.var(cross(grid))
    assert 0.01 < nmse < 0.06
    assert 20 <= model.n_receptive_fields_[0] <= 60
    assert pred.shape == (grid.shape[0],)
    assert np.all(np.isfinite(conf)) and np.all(conf > 0)


def test_linear_function_learned_exactly_by_one_field():
    rng = np.random.default_rng(2)
    X = rng.uniform(-1, 1, (400, 2))
    y = 0.7 * X[:, 0] - 1.3 * X[:, 1] + 0.25
    # A very wide kernel: every point activates the one RF above w_gen.
    model = LWPR(init_D=1e-4, random_state=0).fit(X, y)
    assert model.n_receptive_fields_.tolist() == [1]
    Xt = rng.uniform(-1, 1, (200, 2))
    err = model.predict(Xt) - (0.7 * Xt[:, 0] - 1.3 * Xt[:, 1] + 0.25)
    # Exact data and as many PLS directions as inputs, so the only error left
    # is that of statistics gathered with earlier means and PLS axes, which
    # decays with the forgetting factor (measured ~1e-4 after 20 epochs, 4e-3
    # after 3): 1e-3 is 0.025 % of the function's range of 4.
    assert np.max(np.abs(err)) < 1e-3


def test_two_link_arm_10000_points_matches_reference(arm_data, rmse_mm):
    # Reference (../shared/reference/lwpr.md, "Accuracy"): 6.2 mm with init_D=25,
    # init_alpha=10, w_gen=0.2 (30 RFs); 10 % above it is 6.82 mm, ±20 % of the RF count.
    X, Y, Xt, Yt = arm_data
    model = LWPR(init_D=25.0, init_alpha=10.0, w_gen=0.2, random_state=0).fit(X, Y)
    pred, support = model.predict(Xt, return_support=True)
    assert rmse_mm(pred, Yt) < 6.82
    assert support.all()
    assert np.all(np.abs(model.n_receptive_fields_ - 30) <= 6)


@pytest.mark.slow
def test_two_link_arm_narrow_kernels_match_reference(arm_data, rmse_mm):
    # Reference (../shared/reference/lwpr.md, "Accuracy"): 1.35 mm with 110 RFs per output
    # (init_D=100); 10 % above it, and the RF count within about ±15 %.
    X, Y, Xt, Yt = arm_data
    model = LWPR(init_D=100.0, init_alpha=10.0, w_gen=0.2, random_state=0).fit(X, Y)
    assert rmse_mm(model.predict(Xt), Yt) < 1.35 * 1.1
    assert np.all(np.abs(model.n_receptive_fields_ - 110) <= 15)


def test_outputs_are_independent_submodels(arm_data):
    X, Y, Xt, _ = arm_data
    both = LWPR(n_epochs=2, random_state=4).fit(X[:1500], Y[:1500])
    only_y = LWPR(n_epochs=2, random_state=4).fit(X[:1500], Y[:1500, 1])
    np.testing.assert_array_equal(both.predict(Xt[:300])[:, 1], only_y.predict(Xt[:300]))
    assert both.n_receptive_fields_.shape == (2,)
    assert both.n_outputs_ == 2 and both.n_features_in_ == 2


# ------------------------------------------------------- online, determinism


def _state(model: LWPR):
    return model._get_state()[1]


def test_partial_fit_stream_equals_fit_in_the_same_order(arm_data):
    X, Y, Xt, _ = arm_data
    X, Y = X[:1200], Y[:1200]
    streamed = LWPR(random_state=0)
    for start in range(0, 1200, 100):
        streamed.partial_fit(X[start : start + 100], Y[start : start + 100])
    at_once = LWPR(random_state=0).partial_fit(X, Y)
    fitted = LWPR(shuffle=False, random_state=0).fit(X, Y, n_epochs=1)
    for other in (at_once, fitted):
        for key, arr in _state(streamed).items():
            np.testing.assert_array_equal(arr, _state(other)[key])
        np.testing.assert_array_equal(streamed.predict(Xt[:500]), other.predict(Xt[:500]))
    assert streamed.n_updates_ == 1200  # every sample streamed once


def test_same_seed_same_model_other_seed_other_model(arm_data):
    X, Y, Xt, _ = arm_data
    a = LWPR(n_epochs=2, random_state=7).fit(X[:1000], Y[:1000])
    b = LWPR(n_epochs=2, random_state=7).fit(X[:1000], Y[:1000])
    c = LWPR(n_epochs=2, random_state=8).fit(X[:1000], Y[:1000])
    np.testing.assert_array_equal(a.predict(Xt[:500]), b.predict(Xt[:500]))
    assert not np.array_equal(a.predict(Xt[:500]), c.predict(Xt[:500]))
    # fit resets: a second fit gives the same model again.
    a.fit(X[:1000], Y[:1000])
    np.testing.assert_array_equal(a.predict(Xt[:500]), b.predict(Xt[:500]))


def test_update_budget_caps_the_passes_but_not_below_one(arm_data):
    # 1000 rows with a budget of 3500 updates: 3 whole passes, the model of n_epochs=3 to the
    # bit; a budget below one pass still makes one.
    X, Y, Xt, _ = arm_data
    X, Y = X[:1000], Y[:1000]
    budget = LWPR(n_epochs=20, max_updates=3500, random_state=3).fit(X, Y)
    three = LWPR(n_epochs=3, random_state=3).fit(X, Y)
    np.testing.assert_array_equal(budget.predict(Xt[:300]), three.predict(Xt[:300]))
    assert budget.n_updates_ == three.n_updates_ == 3000
    assert LWPR(max_updates=10, random_state=3).fit(X, Y).n_updates_ == 1000
    # Small data keeps every pass of n_epochs.
    assert LWPR(n_epochs=4, max_updates=10**6, random_state=3).fit(X, Y).n_updates_ == 4000


@pytest.mark.parametrize(
    "params",
    [
        {},  # diagonal metrics, the library's defaults
        {"diag_only": False, "meta": True, "init_alpha": 250.0, "w_gen": 0.2},
        {"w_prune": 0.6, "w_gen": 0.3},  # pruning
    ],
)
def test_width_specialised_kernels_equal_the_generic_ones_bit_for_bit(
    arm_data, params, monkeypatch
):
    # The compiled update and prediction exist once with the width known at
    # compile time (unrolled loops) and once generic; they do the same
    # arithmetic in the same order, so every number must agree exactly.
    X, Y, Xt, _ = arm_data
    models, preds = [], []
    for threshold in (10**12, 0):  # generic, then specialised
        monkeypatch.setattr(_lwpr_core, "MIN_WORK_SPECIALISED", threshold)
        model = LWPR(n_epochs=3, random_state=3, **params).fit(X[:800], Y[:800])
        models.append(model)
        preds.append(model.predict(Xt[:300], return_conf=True, return_support=True))
    for key, arr in _state(models[0]).items():
        np.testing.assert_array_equal(arr, _state(models[1])[key])
    for got, want in zip(preds[1], preds[0], strict=True):
        np.testing.assert_array_equal(got, want)
    # The threshold is 0 now: specialised up to MAX_UNROLLED inputs, generic above.
    assert _lwpr_core.dims_of(2, 1) == (0, 0)
    assert isinstance(_lwpr_core.dims_of(_lwpr_core.MAX_UNROLLED + 1, 1), np.ndarray)


# ------------------------------------------------------------------ support


def test_points_without_support_use_nearest_field_and_are_flagged(small_model):
    inside = np.array([[0.5, 1.0]])
    far = np.array([[5.0, -4.0]])
    pred, conf, support = small_model.predict(
        np.vstack([inside, far]), return_conf=True, return_support=True
    )
    assert support.tolist() == [[True, True], [False, False]]
    assert np.all(np.isfinite(pred))
    assert np.all(np.isfinite(conf[0])) and np.all(np.isinf(conf[1]))


def test_untrained_field_is_not_silently_zero():
    model = LWPR().partial_fit([[0.3, 0.4]], [1.5])
    pred, support = model.predict([[0.3, 0.4], [2.0, 2.0]], return_support=True)
    np.testing.assert_allclose(pred, [1.5, 1.5])
    assert not support.any()


# ---------------------------------------------------------------- bad input


def test_predict_before_fit_raises():
    with pytest.raises(NotFittedError):
        LWPR().predict([[0.0, 0.0]])


def test_bad_shapes_and_values_raise(small_model):
    with pytest.raises(ValueError, match="expecting 2 features"):
        small_model.predict(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="y is None"):
        LWPR().fit(np.zeros((3, 2)), None)
    with pytest.raises(ValueError, match="columns"):
        small_model.partial_fit(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="same number of rows"):
        LWPR().fit(np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        LWPR().fit([[0.0, np.nan]], [1.0])
    with pytest.raises(ValueError, match=r"NaN|infinity"):
        small_model.predict([[np.inf, 0.0]])
    with pytest.raises(ValueError, match="2-D"):
        LWPR().fit(np.zeros(5), np.zeros(5))


@pytest.mark.parametrize(
    ("params", "error"),
    [
        ({"w_gen": 0.0}, ValueError),
        ({"w_gen": 1.5}, ValueError),
        ({"init_D": -1.0}, ValueError),
        ({"init_D": [[1.0, 2.0], [2.0, 1.0]]}, ValueError),
        ({"init_D": [1.0, 2.0, 3.0]}, ValueError),
        ({"init_alpha": 0.0}, ValueError),
        ({"n_epochs": 0}, ValueError),
        ({"n_epochs": 2.5}, TypeError),
        ({"init_lambda": 1.5}, ValueError),
        ({"penalty": -1.0}, ValueError),
        ({"norm_in": [1.0, 0.0]}, ValueError),
        ({"diag_only": "yes"}, TypeError),
        ({"w_cutoff": 1.0}, ValueError),
        ({"max_updates": 0}, ValueError),
        ({"max_updates": 1.5e5}, TypeError),
    ],
)
def test_invalid_parameters_raise(params, error):
    with pytest.raises(error):
        LWPR(**params).fit(np.zeros((3, 2)), np.zeros(3))


def test_matrix_init_d_and_normalisation_are_accepted(arm_data, rmse_mm):
    X, Y, Xt, Yt = arm_data
    model = LWPR(
        init_D=[[25.0, 5.0], [5.0, 25.0]],
        diag_only=False,
        norm_in=[1.0, 1.0],
        norm_out=0.1,
        n_epochs=2,
        random_state=0,
    ).fit(X[:2000], Y[:2000])
    # A smoke bound (2 epochs on 2000 points): predicting the mean position gives 306 mm
    # (the spread of this arm's end effector), the reference defaults 7.2 mm on 10 000
    # points (../shared/reference/lwpr.md); 30 mm means the model has learnt the arm.
    assert rmse_mm(model.predict(Xt[:1000]), Yt[:1000]) < 30.0
    assert clone(model).get_params()["init_D"] == [[25.0, 5.0], [5.0, 25.0]]


# -------------------------------------------------------------------- files


def test_save_load_round_trip_is_bit_for_bit(small_model, arm_data, tmp_path):
    _, _, Xt, _ = arm_data
    path = tmp_path / "lwpr.npz"
    small_model.save(path)
    for loaded in (LWPR.load(path), load(path)):
        for got, want in zip(
            loaded.predict(Xt[:1000], return_conf=True, return_support=True),
            small_model.predict(Xt[:1000], return_conf=True, return_support=True),
            strict=True,
        ):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(loaded.n_receptive_fields_, small_model.n_receptive_fields_)


def test_training_continues_identically_after_load(arm_data, tmp_path):
    X, Y, Xt, _ = arm_data
    model = LWPR(random_state=0).partial_fit(X[:800], Y[:800])
    model.save(tmp_path / "m.npz")
    loaded = LWPR.load(tmp_path / "m.npz")
    model.partial_fit(X[800:1600], Y[800:1600])
    loaded.partial_fit(X[800:1600], Y[800:1600])
    np.testing.assert_array_equal(model.predict(Xt[:500]), loaded.predict(Xt[:500]))


# ------------------------------------------------------------ scikit-learn


@parametrize_with_checks([LWPR(n_epochs=2, random_state=0)])
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)
