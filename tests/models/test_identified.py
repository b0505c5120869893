"""The identified inverse-dynamics model: recovery, payload, physical consistency, contract."""

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from local_procrustes.models.identified import IdentifiedDynamics, is_consistent, pseudo_inertia
from local_procrustes.robots.dynamics import ArmDynamics, UnmodelledEffects, typical_effects

EPS = np.finfo(np.float64).eps


def _states(arm, n, seed):
    rng = np.random.default_rng(seed)
    nj = arm.n_joints
    q = rng.uniform(np.maximum(arm.lower, -2.5), np.minimum(arm.upper, 2.5), (n, nj))
    return np.hstack([q, rng.uniform(-1, 1, (n, nj)), rng.uniform(-2, 2, (n, nj))])


def _torques(arm, X, **kw):
    nj = arm.n_joints
    return arm.inverse_dynamics(X[:, :nj], X[:, nj : 2 * nj], X[:, 2 * nj :], **kw)


def _true_vector(arm):
    params = np.concatenate(
        [arm.model_true.inertias[j].toDynamicParameters() for j in range(1, arm.model_true.njoints)]
    )
    per_joint = [
        np.broadcast_to(np.asarray(getattr(arm.effects, k), float), (arm.n_joints,))
        for k in ("viscous", "coulomb", "armature")
    ]
    return np.concatenate([params, *per_joint])


@pytest.fixture(scope="module")
def ur10():
    effects = typical_effects("ur10", random_state=0).without("noise")
    return ArmDynamics("ur10", effects)


def test_identification_recovers_the_identifiable_parameters(ur10):
    """Noise-free samples of the true arm (payload, friction, armature): the fitted model
    equals the truth on every direction the data identify.

    The regressor holds the true model exactly (Pinocchio's rigid body + the simulator's
    friction form with the same v_c), so the least-squares residual is rounding: with a
    ridge of 1e-12 (relative to the columns' scale) the identifiable combinations move by
    ~1e-12 relative, and conditioning (cond(A) < 1e5 here) turns eps into < 1e-10.
    """
    X, Xt = _states(ur10, 300, 1), _states(ur10, 500, 2)
    model = IdentifiedDynamics("ur10", alpha=1e-12).fit(X, _torques(ur10, X))
    truth = _true_vector(ur10)
    assert model.base_parameter_error(truth, Xt) < 1e-6
    Tt = _torques(ur10, Xt)
    np.testing.assert_allclose(model.predict(Xt), Tt, atol=1e-6 * np.abs(Tt).max())
    assert np.all(is_consistent(model.parameters_))
    # The description alone is far from these torques (what there is to identify).
    nominal = IdentifiedDynamics("ur10").nominal_parameters()
    gap = np.concatenate([nominal, np.zeros(18)]) - truth
    assert np.abs(gap).max() > 1.0


def test_a_payload_is_found_in_the_last_body():
    """2 kg on the tool of a known UR5: identifying only the last body gives its mass + 2 kg
    and first moment + 2 kg * centre, noise-free, to rounding (1e-9 relative)."""
    arm = ArmDynamics("ur5", UnmodelledEffects(payload_mass=2.0, payload_offset=(0.0, 0.02, 0.1)))
    X = _states(arm, 200, 3)
    model = IdentifiedDynamics("ur5", bodies=[-1], friction=False, armature=False, alpha=1e-12)
    model.fit(X, _torques(arm, X))
    found = model.parameters_.reshape(-1, 10)
    nominal = model.nominal_parameters().reshape(-1, 10)
    true_last = arm.model_true.inertias[6].toDynamicParameters()
    np.testing.assert_array_equal(found[:-1], nominal[:-1])  # the other bodies: the prior
    assert found[-1, 0] - nominal[-1, 0] == pytest.approx(2.0, rel=1e-9)
    np.testing.assert_allclose(found[-1], true_last, rtol=0, atol=1e-8 * np.abs(true_last).max())


@pytest.mark.parametrize("name", ["ur10", "panda"])
def test_every_fit_is_physically_consistent(name):
    """Few noisy samples, where the ridge solution breaks consistency: the projection and
    the log-Cholesky refinement give positive-definite pseudo-inertias, friction >= 0."""
    arm = ArmDynamics(name, typical_effects(name, random_state=0))
    projected = []
    for n, seed in ((12, 4), (20, 5), (40, 6)):
        X = _states(arm, n, seed)
        model = IdentifiedDynamics(name, random_state=0).fit(
            X, _torques(arm, X, noise=True, random_state=seed)
        )
        assert np.all(np.linalg.eigvalsh(pseudo_inertia(model.parameters_))[:, 0] > 0)
        for value in (model.viscous_, model.coulomb_, model.armature_):
            assert np.all(value >= 0)
        projected.append(model.projected_)
    assert any(projected)  # the projection path was exercised, not only the easy one


def test_prior_from_another_robot_and_save_load(tmp_path, ur10):
    X = _states(ur10, 30, 7)
    T = _torques(ur10, X)
    prior = IdentifiedDynamics("ur10").nominal_parameters() * 1.1  # consistent (scaled)
    model = IdentifiedDynamics("ur10", prior=prior, random_state=0).fit(X, T)
    grid = np.logspace(-8, 6, 29)
    assert model.cv_errors_.shape == (29, 29)
    assert model.alpha_ in grid and model.payload_alpha_ in grid
    model.save(tmp_path / "id.npz")
    back = IdentifiedDynamics.load(tmp_path / "id.npz")
    np.testing.assert_array_equal(back.predict(X), model.predict(X))
    assert back.payload_alpha_ == model.payload_alpha_
    assert back.get_params() == model.get_params() | {"prior": list(prior)}


def test_errors(ur10):
    X = _states(ur10, 10, 8)
    T = _torques(ur10, X)
    with pytest.raises(NotFittedError):
        IdentifiedDynamics("ur10").predict(X)
    with pytest.raises(ValueError, match="18 columns"):
        IdentifiedDynamics("ur10").fit(X[:, :17], T)
    with pytest.raises(ValueError, match="prior must hold"):
        IdentifiedDynamics("ur10", prior=np.ones(5)).fit(X, T)
    with pytest.raises(ValueError, match="physically consistent"):
        IdentifiedDynamics("ur10", prior=-IdentifiedDynamics("ur10").nominal_parameters()).fit(X, T)
    with pytest.raises(ValueError, match="bodies"):
        IdentifiedDynamics("ur10", bodies=[6]).fit(X, T)
    with pytest.raises(ValueError, match="unknown arm"):
        IdentifiedDynamics("ur11").fit(X, T)
    with pytest.raises(ValueError, match="sample_weight"):
        IdentifiedDynamics("ur10").fit(X, T, sample_weight=np.zeros(10))
    model = IdentifiedDynamics("ur10", alpha=1e-3).fit(X, T)
    with pytest.raises(ValueError, match=r"columns|features"):
        model.predict(X[:, :5])


# scikit-learn's data-generating checks feed X of 1-30 arbitrary columns; this model's X is
# the arm's [q, qd, qdd] (18 columns for a UR5) and it refuses any other width with a
# ValueError naming the expected columns. Those checks are marked; the same properties are
# checked on the arm's own rows below (fit returns self, parameters untouched, idempotent,
# sample order, pickling, n_features_in_).
_WIDTH = "X must be the arm's [q, qd, qdd] (18 columns), which the check's data are not"
_DATA_CHECKS = (
    "check_fit_score_takes_y check_estimators_overwrite_params check_dont_overwrite_parameters "
    "check_estimators_fit_returns_self check_readonly_memmap_input "
    "check_n_features_in_after_fitting check_positive_only_tag_during_fit "
    "check_estimators_dtypes check_sample_weights_not_an_array check_sample_weights_list "
    "check_all_zero_sample_weights_error check_sample_weights_shape "
    "check_sample_weights_not_overwritten check_sample_weight_equivalence_on_dense_data "
    "check_dtype_object check_pipeline_consistency check_estimators_nan_inf "
    "check_estimators_pickle check_f_contiguous_array_estimator check_regressors_train "
    "check_regressor_data_not_an_array check_regressor_multioutput "
    "check_regressors_no_decision_function check_regressors_int "
    "check_methods_sample_order_invariance check_methods_subset_invariance "
    "check_fit2d_1feature check_dict_unchanged check_fit_idempotent check_fit_check_is_fitted "
    "check_n_features_in check_fit2d_predict1d "
    "check_supervised_y_2d "
    "check_regressors_int"
).split()


@parametrize_with_checks(
    [IdentifiedDynamics("ur5", alpha=1e-3)],
    expected_failed_checks=lambda est: dict.fromkeys(_DATA_CHECKS, _WIDTH),
)
def test_sklearn_contract(estimator, check):
    check(estimator)


def test_contract_on_the_arms_rows():
    import pickle

    from sklearn.base import clone

    arm = ArmDynamics("ur5", typical_effects("ur5", random_state=1))
    X = _states(arm, 40, 9)
    T = _torques(arm, X, noise=True, random_state=0)
    est = IdentifiedDynamics("ur5", random_state=0)
    params = clone(est).get_params()
    assert est.fit(X, T) is est
    assert est.get_params() == params and est.n_features_in_ == 18
    first = est.predict(X)
    np.testing.assert_array_equal(clone(est).fit(X, T).predict(X), first)  # idempotent
    perm = np.random.default_rng(0).permutation(len(X))
    np.testing.assert_allclose(est.predict(X[perm]), first[perm], rtol=0, atol=0)
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(est)).predict(X), first)
    with pytest.raises(ValueError, match="requires y"):
        IdentifiedDynamics("ur5").fit(X, None)


def test_contiguous_folds_for_rows_in_time_order(ur10):
    """cv_shuffle=False splits the rows in the order given: the folds, hence the CV errors,
    do not depend on random_state (shuffled folds do)."""
    X = _states(ur10, 60, 5)
    y = _torques(ur10, X) + np.random.default_rng(0).normal(0, 0.5, (60, 6))
    grid = dict(alphas=[1e-6, 1e-3, 1.0], cv=3)
    fixed = [IdentifiedDynamics("ur10", cv_shuffle=False, random_state=s, **grid).fit(X, y)
             for s in (0, 1)]  # fmt: skip
    np.testing.assert_array_equal(fixed[0].cv_errors_, fixed[1].cv_errors_)
    shuffled = [IdentifiedDynamics("ur10", random_state=s, **grid).fit(X, y) for s in (0, 1)]
    assert not np.array_equal(shuffled[0].cv_errors_, shuffled[1].cv_errors_)
    with pytest.raises(TypeError, match="cv_shuffle must be a bool"):
        IdentifiedDynamics("ur10", cv_shuffle="no").fit(X, y)


def test_joint_names_are_the_descriptions():
    names = IdentifiedDynamics("ur5").joint_names()
    assert names[0] == "shoulder_pan_joint" and len(names) == 6


def test_a_consistent_optimum_on_the_boundary_is_kept(ur10):
    """Noise-free rows of a weakly exciting trajectory: the ridge solution (data on the
    identified directions, the prior elsewhere) is inconsistent, and the consistent optimum
    has a body on the boundary (a singular pseudo-inertia). The fit must keep that optimum,
    its eigenvalues floored (a move of ~1e-6 of the body's scale, ``_EIG_FLOOR``), not fall
    back to the projected ridge solution (an error of 8e-4 of the torques before the fix).
    """
    from local_procrustes.excitation import fourier_excitation

    traj = fourier_excitation(ur10, duration=5, rate=20, half_width=0.3, random_state=0)
    X = np.hstack([traj.q, traj.qd, traj.qdd])
    T = ur10.inverse_dynamics(traj.q, traj.qd, traj.qdd)
    # One weight for every body: with the payload's own weight the folds trust the
    # description's inner bodies and the ridge solution stays consistent.
    model = IdentifiedDynamics("ur10", payload=False, random_state=0).fit(X, T)
    assert model.projected_
    assert np.all(is_consistent(model.parameters_))
    # Eigenvalue floors of 1e-6 relative move each body's torques by ~1e-6 of its share:
    # 1e-5 of the largest torque leaves a 10x margin (measured 9e-8).
    assert np.abs(model.predict(X) - T).max() < 1e-5 * np.abs(T).max()


def _noisy_rows(arm, n, seed):
    X = _states(arm, n, seed)
    return X, _torques(arm, X) + np.random.default_rng(seed).normal(0, 0.3, (n, arm.n_joints))


def test_payload_weight_is_a_second_ridge_group(ur10):
    """The last body's own weight is only a second ridge group: both weights equal give the
    one-weight fit exactly, and an overwhelming weight on the other bodies pins them to the
    prior, as identifying the last body alone does (a ridge of 1e12 against equations of unit
    scale moves a pinned direction by ~1e-12 relative). The torques' noise (0.01 N m) keeps
    both ridge solutions consistent, so neither goes through the iterative refinement, whose
    stopping point depends on which variables it carries."""
    X = _states(ur10, 80, 11)
    T = _torques(ur10, X) + np.random.default_rng(1).normal(0, 0.01, (80, 6))
    one = IdentifiedDynamics("ur10", payload=False, alpha=1e-2).fit(X, T)
    two = IdentifiedDynamics("ur10", alpha=1e-2, payload_alpha=1e-2).fit(X, T)
    np.testing.assert_allclose(two.parameters_, one.parameters_, rtol=1e-12, atol=1e-12)
    assert two.cv_errors_.size == 0 and (two.alpha_, two.payload_alpha_) == (1e-2, 1e-2)
    pinned = IdentifiedDynamics("ur10", alpha=1e12, payload_alpha=1e-6).fit(X, T)
    last = IdentifiedDynamics("ur10", bodies=[-1], alpha=1e-6).fit(X, T)
    assert not pinned.projected_ and not last.projected_
    nominal = IdentifiedDynamics("ur10").nominal_parameters()
    np.testing.assert_allclose(pinned.parameters_[:-10], nominal[:-10], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(pinned.parameters_, last.parameters_, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(pinned.predict(X), last.predict(X), rtol=1e-6, atol=1e-6)


def test_payload_and_body_weights_by_cross_validation(ur10):
    """Both weights searched: the (n, n) errors of the grid's pairs, the pair at their
    minimum; one weight given: the other's errors; payload=False: one weight for all. The
    batched solve of the folds equals solving each weight pair on its own."""
    from local_procrustes.models.identified import _ridge_solve

    X, T = _noisy_rows(ur10, 60, 12)
    grid = [1e-6, 1e-2, 1e2, 1e6]
    both = IdentifiedDynamics("ur10", alphas=grid, cv=3, random_state=0).fit(X, T)
    assert both.cv_errors_.shape == (4, 4)
    i, j = np.unravel_index(np.argmin(both.cv_errors_), (4, 4))
    assert (both.alpha_, both.payload_alpha_) == (grid[i], grid[j])
    given = IdentifiedDynamics("ur10", alphas=grid, cv=3, payload_alpha=grid[j], random_state=0)
    np.testing.assert_allclose(given.fit(X, T).cv_errors_, both.cv_errors_[:, j], rtol=1e-9)
    one = IdentifiedDynamics("ur10", alphas=grid, cv=3, payload=False, random_state=0).fit(X, T)
    assert one.cv_errors_.shape == (4,) and one.payload_alpha_ == one.alpha_
    np.testing.assert_allclose(one.cv_errors_, np.diag(both.cv_errors_), rtol=1e-9)

    # The batched folds against one solve per fold and weight (ridge shapes all ones).
    rng = np.random.default_rng(3)
    A, b = rng.normal(size=(30, 2, 5)), rng.normal(size=(30, 2))
    pens = [np.r_[1.0, 1.0, 0, 0, 0], np.r_[0, 0, 1.0, 1.0, 0]]
    fixed = np.r_[0, 0, 0, 0, 1e-8]
    est = IdentifiedDynamics("ur10", cv=3, random_state=0)
    got = est._cross_validate(A, b, pens, [grid, grid], fixed)
    folds = np.array_split(np.random.RandomState(0).permutation(30), 3)
    want = np.zeros((4, 4))
    for test in folds:
        train = np.setdiff1d(np.arange(30), test)
        At, bt = A[train].reshape(-1, 5), b[train].reshape(-1)
        for a, wa in enumerate(grid):
            for c, wc in enumerate(grid):
                d = _ridge_solve(At.T @ At, At.T @ bt, wa * pens[0] + wc * pens[1] + fixed)
                want[a, c] += np.sum((A[test].reshape(-1, 5) @ d - b[test].reshape(-1)) ** 2)
    np.testing.assert_allclose(got, want / 60, rtol=1e-9)


def test_payload_parameter_errors(ur10):
    X, T = _noisy_rows(ur10, 20, 13)
    with pytest.raises(TypeError, match="payload must be a bool"):
        IdentifiedDynamics("ur10", payload="yes").fit(X, T)
    with pytest.raises(ValueError, match="payload_alpha"):
        IdentifiedDynamics("ur10", payload_alpha=-1.0).fit(X, T)
