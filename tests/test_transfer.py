import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor

from local_procrustes import Procrustes
from local_procrustes.robots import planar_2link
from local_procrustes.transfer import (
    TransferResult,
    ground_truth,
    make_learner,
    mapping_scores,
    model_scores,
    no_transfer,
    transfer_and_evaluate,
)


def _rows(arm, q):
    return np.hstack([q, arm.fk(q)])


@pytest.fixture(scope="module")
def data():
    source = planar_2link(0.3, 0.25)
    target = planar_2link(0.6, 0.5)  # same link ratio: the map is exactly linear (scale 2)
    q_src = source.sample(400, random_state=0)
    q_pairs = source.sample(30, random_state=1)
    q_test = source.sample(200, random_state=2)
    return {
        "Z_source": _rows(source, q_src),
        "Z_true": _rows(target, q_src),
        "Zs_pairs": _rows(source, q_pairs),
        "Zt_pairs": _rows(target, q_pairs),
        "q_test": q_test,
        "x_test": target.fk(q_test),
    }


def _run(data, mapping, **kw):
    kw.setdefault("learner", KNeighborsRegressor(n_neighbors=3))
    return transfer_and_evaluate(
        mapping,
        data["Z_source"],
        data["Zs_pairs"],
        data["Zt_pairs"],
        data["q_test"],
        data["x_test"],
        n_joints=2,
        Z_target_true=data["Z_true"],
        **kw,
    )


def test_linear_relation_is_transferred_exactly(data):
    result = _run(data, Procrustes(), method="pa")
    assert isinstance(result, TransferResult)
    assert result.method == "pa"
    assert result.n_train == 30
    assert result.n_model_data == 430  # 400 transferred rows + 30 target pairs
    assert result.kept_fraction == 1.0
    # An exactly linear relation: PA recovers it to rounding (eps * |x| ~ 1e-16 m, times the
    # conditioning of the whitening), far below 1e-10 m.
    assert result.mapping_rmse < 1e-10
    assert result.mapping_rmse_x < 1e-10
    assert result.mapping_success_rate == 1.0
    # The model trains on exact target data: better than on the 30 pairs alone.
    alone = no_transfer(
        data["Zt_pairs"], data["q_test"], data["x_test"], n_joints=2, learner=KNeighborsRegressor(3)
    )
    assert result.model_rmse < alone.model_rmse
    assert np.isnan(alone.mapping_rmse) and alone.n_clusters is None
    assert alone.method == "no_transfer" and alone.n_model_data == 30


def test_train_on_variants(data):
    both = _run(data, Procrustes(), train_on="both")
    transferred = _run(data, Procrustes(), train_on="transferred")
    target = _run(data, Procrustes(), train_on="target")
    assert (both.n_model_data, transferred.n_model_data, target.n_model_data) == (430, 400, 30)
    assert target.mapping_rmse == both.mapping_rmse  # the mapping is scored either way


def test_ground_truth_goes_through_the_same_path(data):
    Z_truth = data["Z_true"]
    lwpr = make_learner("lwpr", random_state=0)  # the default learner, seeded
    gt = ground_truth(Z_truth, data["q_test"], data["x_test"], n_joints=2, learner=lwpr)
    assert gt.method == "ground_truth" and gt.n_train == Z_truth.shape[0]
    same = transfer_and_evaluate(
        None,
        None,
        None,
        Z_truth,
        data["q_test"],
        data["x_test"],
        n_joints=2,
        learner=lwpr,
        method="ground_truth",
    )
    assert same.model_rmse == gt.model_rmse


def test_learner_and_mapping_are_cloned(data):
    learner = KNeighborsRegressor(n_neighbors=3)
    mapping = Procrustes()
    _run(data, mapping, learner=learner)
    assert not hasattr(learner, "n_features_in_")
    assert not hasattr(mapping, "coef_")


class _Shift:
    """A mapping that is not a scikit-learn estimator: mean shift between the sides."""

    def fit(self, Xs, Xt):
        self.shift = Xt.mean(0) - Xs.mean(0)
        return self

    def predict(self, X):
        return X + self.shift


def test_any_fit_predict_mapping(data):
    result = _run(data, _Shift())
    assert result.method == "_shift"
    # A shift cannot scale by 2: the target's points are 2x farther from the base, so the
    # error is of the order of the source's workspace spread (centimetres), not rounding.
    assert result.mapping_rmse > 0.01


def test_mapping_scores_by_hand():
    Z_true = np.zeros((4, 4))
    Z_pred = np.zeros((4, 4))
    Z_pred[:, 2] = [0.0, 0.005, 0.02, 0.0]
    Z_pred[:, 0] = [0.0, 0.0, 0.0, 1.0]  # a joint error, outside the end-effector part
    s = mapping_scores(Z_pred, Z_true, n_joints=2)
    assert s.rmse == pytest.approx(np.sqrt((0.005**2 + 0.02**2 + 1.0) / 4))
    assert s.rmse_x == pytest.approx(np.sqrt((0.005**2 + 0.02**2) / 4))
    assert s.mean_error_x == pytest.approx(0.025 / 4)
    assert s.success_rate == 0.75  # 3 of 4 end-effector errors below SUCCESS_THRESHOLD, 1 cm


def test_model_scores_threshold():
    class Const:
        def predict(self, X):
            return np.zeros((len(X), 2))

    x = np.array([[0.0, 0.0], [0.003, 0.004], [0.03, 0.04]])
    s = model_scores(Const(), np.zeros((3, 2)), x)
    # Errors 0, 5 mm and 50 mm (3-4-5 triangles): 2 of 3 below the 1 cm threshold.
    assert s.success_rate == pytest.approx(2 / 3)
    assert s.max_error == pytest.approx(0.05)
    assert s.mean_error == pytest.approx(0.055 / 3)


def test_bad_input(data):
    with pytest.raises(ValueError, match="n_joints"):
        transfer_and_evaluate(
            Procrustes(),
            data["Z_source"],
            data["Zs_pairs"],
            data["Zt_pairs"],
            data["q_test"],
            data["x_test"],
            n_joints=4,
        )
    with pytest.raises(ValueError, match="row-paired"):
        transfer_and_evaluate(
            Procrustes(),
            data["Z_source"],
            data["Zs_pairs"][:10],
            data["Zt_pairs"],
            data["q_test"],
            data["x_test"],
            n_joints=2,
        )
    with pytest.raises(ValueError, match="train_on"):
        _run(data, Procrustes(), train_on="everything")
    with pytest.raises(ValueError, match="needs a mapping"):
        _run(data, None, train_on="transferred")
    with pytest.raises(ValueError, match="learner"):
        make_learner("svm")


# -- the options folded in from the baselines study (residual and feature transfer) --------------


@pytest.fixture(scope="module")
def paper_pair():
    # The paper's 2-link pair: the arms differ in link ratio, so PA transfer is biased.
    source, target = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    q_src = source.sample(400, random_state=0)
    q_pairs = source.sample(30, random_state=10)
    q_test = source.sample(200, random_state=20)
    return {
        "source": source,
        "Z_source": _rows(source, q_src),
        "Zs_pairs": _rows(source, q_pairs),
        "Zt_pairs": _rows(target, q_pairs),
        "q_test": q_test,
        "x_test": target.fk(q_test),
    }


def _run_pair(d, mapping, **kw):
    return transfer_and_evaluate(
        mapping,
        d["Z_source"],
        d["Zs_pairs"],
        d["Zt_pairs"],
        d["q_test"],
        d["x_test"],
        n_joints=2,
        **kw,
    )


def test_new_options_default_to_the_old_pipeline(data):
    # None for both options is the pipeline as before: fit, transfer, train, score.
    knn = KNeighborsRegressor(n_neighbors=3)
    default = _run(data, Procrustes(), learner=knn)
    explicit = _run(data, Procrustes(), learner=knn, residual_learner=None, source_model=None)
    pa = Procrustes().fit(data["Zs_pairs"], data["Zt_pairs"])
    Z_model = np.vstack([pa.predict(data["Z_source"]), data["Zt_pairs"]])
    model = KNeighborsRegressor(n_neighbors=3).fit(Z_model[:, :2], Z_model[:, 2:])
    by_hand = model_scores(model, data["q_test"], data["x_test"])
    for result in (default, explicit):
        assert result.model_rmse == by_hand.rmse
        assert result.model_max_error == by_hand.max_error
    assert explicit.mapping_rmse == default.mapping_rmse
    assert (
        no_transfer(
            data["Zt_pairs"],
            data["q_test"],
            data["x_test"],
            n_joints=2,
            learner=knn,
            source_model=None,
        ).method
        == "no_transfer"
    )


@pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")
def test_residual_learner_fixes_a_weak_learner(paper_pair):
    from sklearn.linear_model import LinearRegression

    from local_procrustes.models import make_gp

    # A clear case: a linear model of the transferred rows is off by ~0.1 m (the
    # 2-link kinematics are far from affine on these ranges), and its residual at
    # the 30 target pairs is a smooth function of the two joints, which a GP
    # learns from that few points (BENCHMARKS.md: a GP on 25 target points alone
    # reaches 0.42 mm). So model + residual must be at least 10 times better.
    opts = {"learner": LinearRegression(), "train_on": "transferred"}
    plain = _run_pair(paper_pair, Procrustes(), **opts)
    residual = _run_pair(paper_pair, Procrustes(), residual_learner=make_gp(2), **opts)
    assert plain.model_rmse > 0.05
    assert residual.model_rmse < 0.1 * plain.model_rmse
    assert residual.n_model_data == plain.n_model_data  # the data the model trained on
    with pytest.raises(ValueError, match="needs a mapping"):
        _run_pair(paper_pair, None, residual_learner=make_gp(2))
    with pytest.raises(TypeError, match="residual_learner"):
        _run_pair(paper_pair, Procrustes(), residual_learner="gp")


def test_source_model_feature_transfer_beats_no_transfer(paper_pair):
    source = paper_pair["source"]
    knn = make_learner("knn")
    alone = no_transfer(
        paper_pair["Zt_pairs"], paper_pair["q_test"], paper_pair["x_test"], n_joints=2, learner=knn
    )
    # A fitted regressor as the source model: it must be used as fitted, not cloned.
    q = source.sample(2000, random_state=99)
    source_model = KNeighborsRegressor(5, weights="distance").fit(q, source.fk(q))
    with_transfer = _run_pair(paper_pair, Procrustes(), learner=knn, source_model=source_model)
    # 30 pairs leave k-NN ~0.1 m off; the 400 transferred rows cover the joint
    # space and PA's bias on this pair is ~0.03 m (BENCHMARKS.md): at least twice better.
    assert with_transfer.model_rmse < 0.5 * alone.model_rmse
    # Without a mapping: k-NN on [theta, x_source(theta)] (the source's exact kinematics).
    feature = no_transfer(
        paper_pair["Zt_pairs"],
        paper_pair["q_test"],
        paper_pair["x_test"],
        n_joints=2,
        learner=knn,
        source_model=source.fk,
    )
    assert feature.method == "feature_transfer" and feature.n_model_data == 30
    # The source's end effector makes the neighbours closer in the workspace
    # (measured 2-7 % better on 10 of 10 seeds; this seed 2 %).
    assert feature.model_rmse < alone.model_rmse
    with pytest.raises(TypeError, match="source_model"):
        no_transfer(
            paper_pair["Zt_pairs"],
            paper_pair["q_test"],
            paper_pair["x_test"],
            n_joints=2,
            source_model=3.0,
        )
