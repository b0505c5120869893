"""learn_target_model: the target's model with transfer or from its own rows, and the verdict."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes import Procrustes
from local_procrustes.models.learn import _copies_of
from local_procrustes.models.target import TargetModel
from local_procrustes.transfer import LearnVerdict, learn_target_model


def _arms(n: int, seed: int, informative: bool = True):
    """Rows [q1, q2, x] of a source and a target sharing the joints.

    The target's x is an affine function of the source's row, so PA maps the source
    exactly: transferred rows are then as good as measured ones. Uninformative: the
    source's x is noise, and the fitted map transfers wrong x.
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, size=(n, 2))
    x_t = np.sin(2.0 * q[:, 0]) * np.cos(1.5 * q[:, 1]) + 0.3 * q[:, 1]
    x_s = (x_t - 0.1) / 2.0 if informative else rng.normal(size=n)
    return np.column_stack([q, x_s]), np.column_stack([q, x_t])


def _learn(informative=True, n_pairs=12, **kw):
    log, _ = _arms(300, 1, informative)
    Zs, Zt = _arms(n_pairs, 0, informative)
    kw = {"mapping": "pa", "random_state": 0, **kw}
    return learn_target_model(log, Zs, Zt, inputs=[0, 1], outputs=[2], **kw)


def test_transfer_pays_when_the_source_maps_exactly():
    model, verdict = _learn()
    assert isinstance(verdict, LearnVerdict) and isinstance(model, TargetModel)
    # 300 exactly transferred rows against 8 own rows a fold of a function with a few
    # oscillations: the GP on 8 rows cannot be within 2x of one on 300.
    assert verdict.factor > 2.0
    assert verdict.kept == "transfer"
    assert verdict.factor == pytest.approx(verdict.error_target_only / verdict.error_with_transfer)
    assert verdict.message.startswith("transfer pays: ")
    assert "lower error than your 12 rows alone" in verdict.message
    assert verdict.n_target == 12 and verdict.n_transferred == 300
    assert model.description == verdict.message
    q = np.random.default_rng(5).uniform(-1.5, 1.5, size=(200, 2))
    x_true = np.sin(2.0 * q[:, 0]) * np.cos(1.5 * q[:, 1]) + 0.3 * q[:, 1]
    rmse = np.sqrt(np.mean((model.predict(q).ravel() - x_true) ** 2))
    # The kept model learned from 312 exact rows: well below the k-fold error of 8 rows.
    assert rmse < verdict.error_target_only / 2


def test_transfer_does_not_pay_from_an_uninformative_source():
    verdict = _learn(informative=False).verdict
    assert verdict.kept == "target_only"
    assert verdict.factor < 1.0
    assert verdict.message.startswith("transfer does not pay here (")
    assert "saved the model of your own rows" in verdict.message


@pytest.mark.parametrize("mode, kept", [("always", "transfer"), ("never", "target_only")])
def test_modes_keep_what_they_say_and_score_both(mode, kept):
    auto = _learn(informative=False).verdict
    forced = _learn(informative=False, transfer=mode).verdict
    assert forced.kept == kept and forced.transfer == mode
    # Both models are scored in every mode, with the same folds and seeds.
    assert forced.error_with_transfer == auto.error_with_transfer
    assert forced.error_target_only == auto.error_target_only


def test_same_seed_same_model_and_verdict():
    a, b = _learn(), _learn()
    assert a.verdict == b.verdict
    q = np.random.default_rng(3).uniform(-1, 1, size=(20, 2))
    np.testing.assert_array_equal(a.model.predict(q), b.model.predict(q))


def test_names_are_kept_and_the_model_saves(tmp_path):
    log, _ = _arms(100, 1)
    Zs, Zt = _arms(12, 0)
    model, _ = learn_target_model(
        log,
        Zs,
        Zt,
        inputs=["q1", "q2"],
        outputs=["x"],
        columns=["q1", "q2", "x"],
        mapping="pa",
        random_state=0,
    )
    assert model.input_names == ["q1", "q2"] and model.output_names == ["x"]
    model.save(tmp_path / "m.npz")
    back = TargetModel.load(tmp_path / "m.npz")
    q = np.random.default_rng(4).uniform(-1, 1, size=(30, 2))
    np.testing.assert_array_equal(back.predict(q), model.predict(q))
    assert back.output_names == ["x"] and back.description == model.description


def test_a_fitted_mapping_is_used_as_given():
    log, _ = _arms(200, 1)
    Zs, Zt = _arms(12, 0)
    pa = Procrustes().fit(Zs, Zt)
    coef = pa.coef_.copy()
    verdict = learn_target_model(
        log, Zs, Zt, inputs=[0, 1], outputs=[2], mapping=pa, transfer="always", random_state=0
    ).verdict
    np.testing.assert_array_equal(pa.coef_, coef)  # not refitted by the folds
    assert verdict.kept == "transfer"


def test_copies_of_the_held_out_pairs_are_found():
    Z = np.random.default_rng(0).normal(size=(50, 3))
    mask = _copies_of(Z, Z[[3, 7]])
    assert mask.sum() == 2 and mask[3] and mask[7]
    assert not _copies_of(Z + 1e-6, Z[[3]]).any()


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"inputs": [0, 1], "outputs": [1]}, "share a column"),
        ({"inputs": [0, 5], "outputs": [2]}, "outside the 3 target columns"),
        ({"inputs": ["a"], "outputs": [2]}, "no target column 'a'"),
        ({"inputs": [0, 1], "outputs": [2], "transfer": "maybe"}, "transfer must be one of"),
        ({"inputs": [0, 1], "outputs": [2], "learner": "svm"}, "learner must be one of"),
    ],
)
def test_bad_arguments_are_named(kw, match):
    log, _ = _arms(50, 1)
    Zs, Zt = _arms(12, 0)
    with pytest.raises(ValueError, match=match):
        learn_target_model(log, Zs, Zt, mapping="pa", **kw)


def test_bad_rows_are_named():
    log, _ = _arms(50, 1)
    Zs, Zt = _arms(12, 0)
    with pytest.raises(ValueError, match="row-paired"):
        learn_target_model(log, Zs[:10], Zt, inputs=[0, 1], outputs=[2], mapping="pa")
    with pytest.raises(ValueError, match="source pairs' columns"):
        learn_target_model(log[:, :2], Zs, Zt, inputs=[0, 1], outputs=[2], mapping="pa")
    with pytest.raises(ValueError, match="at least 6 target rows"):
        learn_target_model(log, Zs[:5], Zt[:5], inputs=[0, 1], outputs=[2], mapping="pa")
    with pytest.raises(TypeError, match="mapping must be"):
        learn_target_model(log, Zs, Zt, inputs=[0, 1], outputs=[2], mapping=3.0)
    with pytest.raises(TypeError, match="sequence of column names or indices"):
        learn_target_model(log, Zs, Zt, inputs="q1", outputs=[2], mapping="pa")


@pytest.mark.parametrize(
    "factor, kept, head",
    [
        (12.0, "transfer", "transfer pays: 12x lower error than your 200 rows alone: saved"),
        (1.0002, "transfer", "transfer barely pays (1.00x lower error than your 200 rows"),
        (0.4, "target_only", "transfer does not pay here (0.4x): saved the model of your own"),
        (0.4, "transfer", "transfer does not pay here (0.4x): saved the model with transfer ("),
    ],
)
def test_the_verdict_line(factor, kept, head):
    from local_procrustes.models.learn import _verdict_message

    line = _verdict_message(0.01, 0.01 * factor, factor, kept, 200, 3)
    assert line.startswith(head)
    assert line.endswith("alone, 3-fold RMSE)")
