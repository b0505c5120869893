"""Confidence and active sampling (``local/_active.py``): support, the gate, ``suggest``."""

import numpy as np
import pytest

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.datasets import paired_samples
from local_procrustes.robots import planar_2link
from local_procrustes.transfer import make_learner, transfer_and_evaluate

SOURCE, TARGET = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)


def lpa(seed=0):
    return LocalProcrustes(latent_dim=3, n_min=7, random_state=seed)


@pytest.fixture(scope="module")
def fitted():
    Zs, Zt = paired_samples(SOURCE, TARGET, 120, random_state=0)
    return lpa().fit(Zs, Zt)


def test_suggest_returns_distinct_valid_indices_deterministically(fitted):
    cand, _ = paired_samples(SOURCE, TARGET, 500, random_state=1)
    idx = fitted.suggest(25, cand)
    assert idx.shape == (25,) and np.unique(idx).size == 25
    assert idx.min() >= 0 and idx.max() < 500
    np.testing.assert_array_equal(idx, fitted.suggest(25, cand))
    Zs, Zt = paired_samples(SOURCE, TARGET, 120, random_state=0)
    np.testing.assert_array_equal(idx, lpa().fit(Zs, Zt).suggest(25, cand))
    # The first pick maximises weight * min(1, dist / h)^2 with a weight in [1, 2]
    # (dist to the nearest reservoir pair, h their median nearest-neighbour
    # distance): no candidate's distance factor exceeds twice the pick's.
    from scipy.spatial import cKDTree

    tree = cKDTree(fitted._latent(fitted.buffer_[:, :4]))
    h = np.median(tree.query(tree.data, k=2)[0][:, 1])
    factor = np.minimum(1.0, tree.query(fitted._latent(cand))[0] / h) ** 2
    assert factor[idx[0]] >= 0.5 * factor.max()


def test_suggest_prefers_unsupported_regions_and_spreads_out():
    # Pairs cover only theta1 < pi/4; candidates cover the whole workspace, so
    # uniform picks would land in the uncovered half half of the time.
    shares = []
    for seed in range(4):
        Zs, Zt = paired_samples(SOURCE, TARGET, 400, random_state=2 + seed)
        half = Zs[:, 0] < np.pi / 4
        est = lpa().fit(Zs[half][:150], Zt[half][:150])
        cand, _ = paired_samples(SOURCE, TARGET, 1000, random_state=3 + seed)
        idx = est.suggest(10, cand)
        shares.append(np.mean(cand[idx, 0] > np.pi / 4))
        picks = est._latent(cand[idx])
        gaps = np.linalg.norm(picks[:, None] - picks[None], axis=2) + np.eye(10) * 1e9
        spacing = np.median(np.sort(np.linalg.norm(cand[:, None] - cand[None], axis=2))[:, 1])
        assert gaps.min() > 2 * spacing
    assert np.mean(shares) >= 0.7


def test_suggest_input_errors(fitted):
    cand, _ = paired_samples(SOURCE, TARGET, 10, random_state=1)
    with pytest.raises(ValueError, match="exceeds the number of candidates"):
        fitted.suggest(11, cand)
    with pytest.raises(ValueError, match="n must be >= 1"):
        fitted.suggest(0, cand)
    with pytest.raises(ValueError, match="X has 3 features"):
        fitted.suggest(2, cand[:, :3])


def test_active_beats_random_on_average(ee_rmse):
    """2-link arms: 40 random pairs, then 3 rounds of 20 pairs from a pool of 1500.

    Averaged in log (geometric mean over 8 runs): either strategy now and then
    gets an LPA fit with one large extrapolation error at the workspace edge,
    which would dominate an arithmetic mean of so few runs.
    """
    Qs, Qt = paired_samples(SOURCE, TARGET, 3000, random_state=99)
    final = {"active": [], "random": []}
    for run in range(8):
        Ps, Pt = paired_samples(SOURCE, TARGET, 1500, random_state=10 + run)
        rng = np.random.default_rng(run)
        start = list(rng.choice(1500, 40, replace=False))
        for mode in final:
            idx = list(start)
            for _ in range(3):
                est = lpa(run).fit(Ps[idx], Pt[idx])
                rest = np.setdiff1d(np.arange(1500), idx)
                if mode == "active":
                    new = rest[est.suggest(20, Ps[rest])]
                else:
                    new = rng.choice(rest, 20, replace=False)
                idx += list(new)
            pred = lpa(run).fit(Ps[idx], Pt[idx]).predict(Qs)
            final[mode].append(ee_rmse(pred[:, 2:], Qt[:, 2:]))
    assert np.mean(np.log(final["active"])) < np.mean(np.log(final["random"]))


def test_gate_drops_points_outside_the_training_support():
    """Mismatched case: target pairs cover theta1 < pi/4 only (half the workspace)."""
    Zs, Zt = paired_samples(SOURCE, TARGET, 600, random_state=4)
    half = Zs[:, 0] < np.pi / 4
    pairs_s, pairs_t = Zs[half][:150], Zt[half][:150]
    data_s, _ = paired_samples(SOURCE, TARGET, 3000, random_state=5)
    test_s, test_t = paired_samples(SOURCE, TARGET, 500, random_state=6)
    est = lpa().fit(pairs_s, pairs_t)
    keep = est.support(data_s).log_likelihood >= est.support_threshold(0.01)
    outside = data_s[:, 0] > np.pi / 4 + 0.2
    inside = data_s[:, 0] < np.pi / 4 - 0.1
    assert not np.any(keep & outside)
    assert np.mean(keep[inside]) > 0.9
    result = transfer_and_evaluate(
        lpa(),
        data_s,
        pairs_s,
        pairs_t,
        test_s[:, :2],
        test_t[:, 2:],
        n_joints=2,
        learner=make_learner("knn"),
        min_support=0.01,
    )
    assert result.kept_fraction == pytest.approx(np.mean(keep))
    with pytest.raises(ValueError, match="needs a mapping with a support score"):
        transfer_and_evaluate(
            Procrustes(),
            data_s,
            pairs_s,
            pairs_t,
            test_s[:, :2],
            test_t[:, 2:],
            n_joints=2,
            learner=make_learner("knn"),
            min_support=0.01,
        )


def test_shared_space_model_supports_suggest_but_not_partial_fit():
    Zs, Zt = paired_samples(SOURCE, TARGET, 150, random_state=7)
    est = LocalProcrustes(shared_dim=3, n_min=7, random_state=0).fit(Zs, Zt[:, 1:])
    cand, _ = paired_samples(SOURCE, TARGET, 300, random_state=8)
    idx = est.suggest(5, cand)
    assert np.unique(idx).size == 5
    assert np.all(np.isfinite(est.support(cand).log_likelihood))
    with pytest.raises(ValueError, match="shared_dim set it is not supported"):
        est.partial_fit(Zs[:10], Zt[:10, 1:])
