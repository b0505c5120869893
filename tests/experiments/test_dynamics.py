"""The dynamics experiment end to end at tiny scale: rows, saved CSV, figures, claims."""

import math

import pytest

pytest.importorskip("pinocchio")

from local_procrustes.experiments import config_for, get
from local_procrustes.report import read_results_csv, write_results_csv


def test_dynamics_tiny_end_to_end(tmp_path):
    module = get("dynamics")
    config = config_for("dynamics", "tiny")
    rows = module.run(config, 0)
    scored = [r for r in rows if r["kind"] == "nmse"]
    methods = {r["method"] for r in scored}
    for learner in config.learners:
        assert f"{learner}:none" in methods and f"truth:{learner}" in methods
        for mapping in config.mappings:
            assert f"{learner}:{mapping}" in methods
    assert "nominal" in methods
    for r in scored:
        assert math.isfinite(r["nmse_mean"]) and r["nmse_max"] >= r["nmse_mean"] >= 0
        assert all(f"nmse_j{j}" in r for j in range(1, 7))
    # The nominal model misses the payload and friction; the learner on plenty of the
    # target's own data must beat it (else the experiment measures nothing).
    nominal = next(r for r in scored if r["method"] == "nominal")
    truth = next(r for r in scored if r["method"] == "truth:semiparametric")
    assert truth["nmse_mean"] < nominal["nmse_mean"]
    tracking = {r["method"]: r for r in rows if r["kind"] == "tracking"}
    assert tracking["true_model"]["joint_rmse"] < tracking["nominal"]["joint_rmse"]
    # Figures and claims are drawn from the saved CSV (cells as strings).
    write_results_csv(rows, tmp_path / "results.csv")
    saved = read_results_csv(tmp_path / "results.csv")
    paths = module.figures(saved, None, tmp_path)
    assert all(p.exists() for p in paths) and len(paths) == 2
    claims = module.claims(saved)
    assert any("nominal" in c.claim for c in claims)
    assert any("tracking" in c.claim for c in claims)


def test_a_reference_even_the_exact_model_cannot_follow_is_skipped(monkeypatch):
    # IK of a fine path can jump at a near-singular posture; then the exact model diverges
    # too, the path tests no model, and the next held-out path is taken (or none at all).
    from dataclasses import replace

    from local_procrustes.control import TrackingResult
    from local_procrustes.experiments import dynamics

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
