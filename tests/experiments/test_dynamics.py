"""The dynamics experiment: tiny end to end, its helpers, and every claim's verdict."""

import math
from dataclasses import replace

import numpy as np
import pytest

from local_procrustes.experiments import config_for, dynamics, get
from local_procrustes.report import read_results_csv, write_results_csv


@pytest.fixture(scope="module")
def tiny_rows():
    config = config_for("dynamics", "tiny")
    return config, get("dynamics").run(config, 0)


def test_dynamics_tiny_end_to_end(tiny_rows, tmp_path):
    config, rows = tiny_rows
    scored = [r for r in rows if r["kind"] == "nmse"]
    methods = {r["method"] for r in scored}
    for learner in config.learners:
        assert f"{learner}:none" in methods and f"truth:{learner}" in methods
        for mapping in config.mappings:
            if learner != "identified":
                assert f"{learner}:{mapping}" in methods
    assert "identified:source" in methods and "nominal" in methods
    # The gated variants equal their own-prior models wherever the gate keeps the
    # description's prior (identified_gp:source_cv is the residual on the gated model).
    assert "identified_gp" in config.learners and "identified_gp:source_cv" in methods
    if "identified_gp" in config.learners:
        by = {(r["pair"], r["method"], r["n_train"]): r["nmse_max"] for r in scored}
        for (pair, method, n), value in by.items():
            if method == "identified_gp:source_cv":
                gate_kept_own = (
                    by[(pair, "identified:source_cv", n)] == by[(pair, "identified:none", n)]
                )
                if gate_kept_own:
                    assert value == by[(pair, "identified_gp:none", n)]
    for r in scored:
        per_joint = [r[f"nmse_j{j}"] for j in range(1, 7)]
        assert r["nmse_max"] == max(per_joint) and r["nmse_mean"] == pytest.approx(
            np.mean(per_joint), rel=1e-12
        )
    # The nominal row is the description's nMSE on the held-out rows, recomputed here.
    pair_seed = dynamics.sub_seeds(0, len(dynamics.PAIRS))[0]
    data = dynamics._pair_data("ur5_ur10", config, pair_seed)
    nominal = dynamics.RigidBodyModel(data.target)(data.X_test)
    expected = np.mean((nominal - data.T_test) ** 2, axis=0) / data.T_test.var(axis=0)
    row = next(r for r in scored if r["method"] == "nominal")
    np.testing.assert_allclose([row[f"nmse_j{j}"] for j in range(1, 7)], expected, rtol=1e-12)
    # The identified model holds the true model's structure: with 60 noisy samples its
    # error is the noise's share (p / N of the noise variance, well below 1e-2 of the
    # torque variance), while the nominal model misses the payload and friction (~1).
    ident = next(r for r in scored if r["method"] == "identified:none")
    assert ident["nmse_max"] < 0.05 < row["nmse_max"]
    tracking = {r["method"]: r for r in rows if r["kind"] == "tracking"}
    assert tracking["true_model"]["joint_rmse"] < tracking["nominal"]["joint_rmse"]
    assert tracking["identified:none"]["joint_rmse"] < 0.1 * tracking["nominal"]["joint_rmse"]
    # Figures and claims are drawn from the saved CSV (cells as strings).
    write_results_csv(rows, tmp_path / "results.csv")
    saved = read_results_csv(tmp_path / "results.csv")
    paths = get("dynamics").figures(saved, None, tmp_path)
    assert all(p.exists() for p in paths) and len(paths) == 2
    verdicts = {c.claim: c.holds for c in get("dynamics").claims(saved)}
    assert verdicts == {c.claim: c.holds for c in get("dynamics").claims(rows)}


def _nmse(pair, method, n, value, learner=None):
    return {
        "pair": pair,
        "method": method,
        "n_train": n,
        "kind": "nmse",
        "nmse_max": value,
        "nmse_mean": value / 2,
    }


def _track(pair, method, value):
    n = 400 if ":" in method else 0
    return {"pair": pair, "method": method, "n_train": n, "kind": "tracking", "joint_rmse": value}


def _rows(table: dict, track: dict, pair="ur5_ur10"):
    rows = [_nmse(pair, "nominal", 0, 5.0)]
    for method, values in table.items():
        rows += [_nmse(pair, method, n, v) for n, v in values.items()]
    rows += [_track(pair, m, v) for m, v in track.items()]
    return rows


def _verdicts(rows) -> dict:
    out = {}
    for c in dynamics.claims(rows):
        key = c.claim.split(": ", 1)[1].split(" (")[0]
        out[key] = c.holds
    return out


NOMINAL = "the nominal model is poor"
REACH = "with transfer, nMSE <= 0.05 on every joint with <= 400 target samples"
RATIO = "samples needed with transfer <= 40 % of the best no-transfer learner's"
AT_100 = "worst-joint nMSE <= 0.01 at N = 100"
AT_400 = "worst-joint nMSE <= 0.005 at N = 400"
NEVER = "transfer never worse than no transfer, best model at every N"
THIRD = "closed-loop tracking RMSE with the transferred model <= 1/3 of the nominal model's"
TENTH = "closed-loop joint RMSE of the best model <= 0.1x the best before the identified model"
BASE = "transfer beats the semiparametric baseline"


def test_every_claim_holds_on_rows_made_to_hold():
    rows = _rows(
        {
            "semiparametric:none": {100: 0.2, 400: 0.1, 1600: 0.08},
            "identified:none": {100: 0.03, 400: 0.02, 1600: 0.01},
            "identified:source": {100: 0.004, 400: 0.002, 1600: 0.001},
        },
        {"nominal": 0.1, "identified:none": 0.01, "identified:source": 0.001},
    )
    v = _verdicts(rows)
    assert v[NOMINAL] is None  # a reference, never a verdict
    # identified:source reaches 0.05 from N = 100; no-transfer identified:none from 100 too.
    assert v[REACH] is True
    assert v[AT_100] is True and v[AT_400] is True
    assert v[NEVER] is True and v[THIRD] is True and v[TENTH] is True and v[BASE] is True
    # Without transfer 0.05 is reached at N = 100 as well: ratio 100 % > 40 %.
    assert v[RATIO] is False
    # Only transfer reaches it (no-transfer never, up to 1600): the ratio bound 100/1600 holds.
    slow = _rows(
        {
            "semiparametric:none": {100: 0.2, 400: 0.1, 1600: 0.08},
            "identified:source": {100: 0.004, 400: 0.002, 1600: 0.001},
        },
        {},
    )
    assert _verdicts(slow)[RATIO] is True


def test_every_claim_says_no_on_rows_made_to_fail():
    rows = _rows(
        {
            "semiparametric:none": {100: 0.02, 400: 0.004},
            "identified:none": {100: 0.015, 400: 0.003},
            "identified:source": {100: 0.5, 400: 0.09},
        },
        {"nominal": 0.1, "identified:none": 0.05, "identified:source": 0.04},
    )
    v = _verdicts(rows)
    assert v[REACH] is False  # the transfer variant never gets below 0.05
    assert v[AT_100] is False  # best 0.015 > 0.01
    assert v[AT_400] is True  # identified:none 0.003: the best model, transfer or not
    assert v[NEVER] is False and v[BASE] is False
    assert v[THIRD] is False  # 0.04 / 0.1 > 1/3
    assert v[TENTH] is False  # 0.04 > 0.0028


def test_undecided_claims_stay_none():
    # No size >= 400 was run and nothing reaches 0.05: the reach claim cannot decide.
    rows = _rows({"identified:none": {100: 0.2}, "identified:source": {100: 0.3}}, {})
    assert _verdicts(rows)[REACH] is None


def test_argmin_ignores_nan():
    assert dynamics._argmin({"a": math.nan, "b": 2.0, "c": 1.0}) == "c"
    assert dynamics._argmin({"a": math.nan, "b": math.nan}) == "a"
    assert dynamics._argmin({}) is None


def test_support_weights_fall_off_away_from_the_pairs():
    rng = np.random.default_rng(0)
    pairs = rng.normal(size=(200, 3))
    w = dynamics._support_weights(pairs, np.vstack([pairs[:5], pairs[:1] + 50.0]))
    np.testing.assert_array_equal(w[:5], 1.0)  # on a pair: distance 0
    assert w[5] < 1e-100  # 50 spreads away: the mapping says nothing there


def test_source_prior_takes_the_matching_bodies_from_the_tip():
    from local_procrustes.models.identified import IdentifiedDynamics

    source = np.arange(70, dtype=float)  # 7 bodies (a Panda)
    _, ur5 = dynamics.arms("panda_ur5", 0)
    prior = dynamics._matching_bodies(source, ur5)
    np.testing.assert_array_equal(prior, source[10:])
    short = dynamics._matching_bodies(np.arange(50, dtype=float), ur5)  # 5 bodies
    own = IdentifiedDynamics("ur5").nominal_parameters()
    np.testing.assert_array_equal(short[:10], own[:10])
    np.testing.assert_array_equal(short[10:], np.arange(50))


def test_a_reference_even_the_exact_model_cannot_follow_is_skipped(monkeypatch):
    # IK of a fine path can jump at a near-singular posture; then the exact model diverges
    # too, the path tests no model, and the next held-out path is taken (or none at all).
    from local_procrustes.control import TrackingResult

    config = replace(config_for("dynamics", "tiny"), n_test_paths=2)
    _, target = dynamics.arms("ur5_ur10", 0)
    calls = []

    def fake(arm, reference, model):
        calls.append(reference)
        unstable = len(calls) == 1 or failing_all
        return TrackingResult(None, None, None, 0.0, 0.0, 0.0, 3 if unstable else -1)

    monkeypatch.setattr(dynamics, "simulate_tracking", fake)
    failing_all = False
    reference, index = dynamics._feasible_reference(config, target, 1.0, 0)
    assert index == 1 and reference is calls[1] and len(calls) == 2
    failing_all = True
    assert dynamics._feasible_reference(config, target, 1.0, 0) == (None, -1)


def test_tracking_claims_take_each_methods_median_over_runs():
    """Three runs of one method, the last an outlier: the claim reads the median (1e-3 rad,
    under 0.1x UR5 -> UR10's 0.028), not the last run's row (1.0 rad)."""
    rows = _rows({"identified:source": {100: 0.004, 400: 0.002}}, {"nominal": 0.1})
    rows += [_track("ur5_ur10", "identified:source", v) for v in (1e-3, 2e-3, 1.0)]
    v = _verdicts(rows)
    assert v[TENTH] is True and v[THIRD] is True
    rows += [_track("ur5_ur10", "identified:source", v) for v in (1.0, 1.0)]
    assert _verdicts(rows)[TENTH] is False  # now the median is 1.0
