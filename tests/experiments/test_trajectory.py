"""The trajectory experiment (Sec. IV-C): faithful pairs, support of the path, purity."""

import numpy as np
import pytest

from local_procrustes import experiments
from local_procrustes.datasets import workspace_pairs
from local_procrustes.experiments import trajectory
from local_procrustes.report import rows_to_csv


def _analytic_ik(links, x):
    """The one solution of the Sec. IV-C arm with theta3 in [-pi/2, 0] (elbow on one side)."""
    l1, l2 = links
    r, z = np.hypot(x[:, 0], x[:, 1]), x[:, 2]
    t3 = -np.arccos(np.clip((r**2 + z**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0))
    t2 = np.arctan2(z, r) - np.arctan2(l2 * np.sin(t3), l1 + l2 * np.cos(t3))
    return np.column_stack([np.arctan2(x[:, 1], x[:, 0]), t2, t3])


def _config(**changes):
    return experiments.config_for("trajectory", "tiny", {"n_runs": 1, **changes})


def test_pairs_share_the_end_effector_and_one_ik_branch():
    # Within the limits each arm reaches a position with one posture, so the pairs are a
    # single-valued map: both sides equal the closed-form IK of their common position.
    config = _config()
    source, target = trajectory._arms(config)
    pairs = workspace_pairs(source, target, 200, random_state=0, method=config.pair_method)
    x = pairs.Z_source[:, 3:]
    np.testing.assert_allclose(pairs.Z_target[:, 3:], x, atol=1e-9)
    np.testing.assert_allclose(
        pairs.Z_source[:, :3], _analytic_ik(config.source_links, x), atol=1e-6
    )
    np.testing.assert_allclose(
        pairs.Z_target[:, :3], _analytic_ik(config.target_links, x), atol=1e-6
    )


def test_default_pairs_back_the_path_and_paths_pairs_do_not():
    # Pairs solved point by point cover the common workspace, so the tracked path is as likely
    # under LPA's mixture as the training pairs; pairs clumped on random joint-space segments
    # leave it off the data (the failure that made LPA lose to PA at quick scale).
    assert trajectory.Config().pair_method == "ik"
    low = {}
    for method in ("ik", "paths"):
        rows = trajectory.run(_config(pair_method=method, n_train=400), 5)
        (lpa,) = [r for r in rows if r["method"] == "lpa"]
        (pa,) = [r for r in rows if r["method"] == "pa"]
        assert "path_low_support" not in pa  # PA has no density: an empty cell
        low[method] = lpa["path_low_support"]
    # BENCHMARKS.md (trajectory, paper scale): 0-1 % of the path below the 1 % support
    # quantile with 'ik', 75 % with 'paths'; at this size the gap must be as clear.
    assert low["ik"] < 0.5
    assert low["paths"] > 0.75


def test_run_is_pure():
    config = _config()
    rows = rows_to_csv(trajectory.run(config, 3))
    assert rows_to_csv(trajectory.run(config, 3)) == rows
    assert rows_to_csv(trajectory.run(config, 4)) != rows  # the seed is used


def test_bad_pair_method_is_a_clear_error():
    with pytest.raises(ValueError, match="method"):
        trajectory.run(_config(pair_method="nearest"), 0)
