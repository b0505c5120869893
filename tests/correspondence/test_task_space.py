"""pair_by_task_space: planted permutations are recovered, ambiguous and far rows rejected."""

import numpy as np
import pytest

from local_procrustes.correspondence import pair_by_task_space


def test_shuffled_noisy_log_with_extra_rows():
    rng = np.random.default_rng(1)
    P = rng.uniform(0, 1, size=(500, 3))  # shared positions
    extra_s = rng.uniform(0, 1, size=(100, 3))
    extra_t = rng.uniform(0, 1, size=(80, 3))
    sigma = 1e-3
    S = np.vstack([P, extra_s]) + rng.normal(scale=sigma, size=(600, 3))
    perm = rng.permutation(580)
    T_rows = np.vstack([P, extra_t]) + rng.normal(scale=sigma, size=(580, 3))
    T = T_rows[perm]
    truth = np.argsort(perm)  # source row i < 500 pairs with target row truth[i]
    tol = 5 * sigma * np.sqrt(6)
    found = pair_by_task_space(S, T, tol)
    planted = found.source_index < 500
    # Every accepted pair of a shared position is its planted partner.
    np.testing.assert_array_equal(found.target_index[planted], truth[found.source_index[planted]])
    # Mean spacing of 1 000 random points in the unit cube is ~5 cm >> tol, so nearly all
    # planted pairs are found and extra rows rarely match.
    assert planted.sum() >= 480
    assert (~planted).sum() <= 5
    assert found.fraction_source == pytest.approx(len(found) / 600)
    assert np.unique(found.target_index).size == len(found)
    assert np.all((found.confidence >= 0) & (found.confidence <= 1))


def test_ambiguous_match_is_rejected():
    S = np.array([[0.0, 0.0], [10.0, 10.0]])
    T = np.array([[0.1, 0.0], [-0.11, 0.0], [10.0, 10.0]])  # two near-equal rivals for S[0]
    found = pair_by_task_space(S, T, tol=1.0)
    assert list(found.source_index) == [1]
    assert found.info["n_ambiguous"] == 1
    loose = pair_by_task_space(S, T, tol=1.0, ratio=1.0)
    assert list(loose.source_index) == [0, 1]


def test_far_rows_are_not_paired():
    S = np.array([[0.0, 0.0], [5.0, 5.0]])
    T = np.array([[0.0, 0.05], [5.0, 7.0]])
    found = pair_by_task_space(S, T, tol=0.1)
    assert list(zip(found.source_index, found.target_index, strict=True)) == [(0, 0)]
    assert found.info["n_too_far"] == 1
    assert found.fraction_source == found.fraction_target == 0.5


def test_duplicated_rows_are_ambiguous():
    S = np.array([[0.0, 0.0]])
    T = np.array([[0.0, 0.0], [0.0, 0.0]])
    assert len(pair_by_task_space(S, T, tol=0.1)) == 0


def test_bad_input():
    X = np.zeros((3, 2))
    with pytest.raises(ValueError, match="tol"):
        pair_by_task_space(X, X, tol=0.0)
    with pytest.raises(ValueError, match="same columns"):
        pair_by_task_space(X, np.zeros((3, 3)), tol=1.0)
    with pytest.raises(ValueError, match="ratio"):
        pair_by_task_space(X, X, tol=1.0, ratio=1.5)
