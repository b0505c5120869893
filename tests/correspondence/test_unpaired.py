"""pair_unpaired: a permuted affine copy of a cloud is matched back exactly; ties are flagged."""

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from local_procrustes import Procrustes
from local_procrustes.correspondence import pair_unpaired
from local_procrustes.mappings import LocalGPMapping


def _asymmetric_cloud(n, rng):
    # Skewed, anisotropic, no mirror symmetry: its shape fixes the alignment. Bounded, so
    # that no single row has the leverage to hold a wrong match in place (ICP's known
    # local optimum with heavy tails).
    z0 = 2.0 * rng.uniform(size=n) ** 2
    z1 = 0.5 * rng.uniform(-1, 1, size=n) + 0.3 * z0**2
    z2 = 0.7 * rng.uniform(-1, 1, size=n) + 0.2 * z0
    return np.column_stack([z0, z1, z2])


@pytest.fixture(scope="module")
def planted():
    rng = np.random.default_rng(3)
    X = _asymmetric_cloud(150, rng)
    A = np.array([[0.5, 0.1, 0.0], [0.0, 2.0, 0.3], [0.2, 0.0, -1.0], [1.0, 1.0, 1.0]])
    Y = X @ A.T + np.array([1.0, -2.0, 0.5, 3.0])
    perm = rng.permutation(150)
    return X, Y[perm], np.argsort(perm)


def test_permuted_affine_copy_is_recovered(planted):
    X, Y, truth = planted
    found = pair_unpaired(X, Y, mappings=Procrustes(), random_state=0)
    # An affine map explains the clouds exactly, so nearest neighbours in the mapped
    # space are the planted partners once the alignment is right.
    np.testing.assert_array_equal(found.target_index[np.argsort(found.source_index)], truth)
    assert found.fraction_source == 1.0 and found.fraction_target == 1.0
    assert found.info["stages"][0]["converged"]
    assert np.all((found.confidence > 0) & (found.confidence <= 1))


def test_an_asymmetric_cloud_is_not_ambiguous(planted):
    # The planted map fits exactly; every other alignment of a cloud without symmetry
    # leaves a residual far above it, so nothing ties.
    X, Y, _ = planted
    found = pair_unpaired(X, Y, mappings=Procrustes(), random_state=0)
    assert found.info["ambiguous"] == []
    alts = found.info["alternatives"]
    assert len(alts) == 2 and sorted(a["alignment"] for a in alts) == [1, 2]
    assert all(a["residual"] > 1e3 * found.info["stages"][0]["residual"] for a in alts)


def test_a_mirror_symmetric_cloud_is_ambiguous_and_both_alignments_are_given():
    # Rows and their mirror images z2 -> -z2: the affine copy is matched exactly by the
    # planted map and by the planted map after the mirror, two different correspondences
    # that the clouds cannot tell apart. The tie is flagged, and `alignment` gives each.
    rng = np.random.default_rng(4)
    half = _asymmetric_cloud(80, rng)
    half[:, 2] = np.abs(half[:, 2]) + 0.05
    X = np.vstack([half, half * [1.0, 1.0, -1.0]])
    A = np.array([[0.5, 0.1, 0.0], [0.0, 2.0, 0.3], [0.2, 0.0, -1.0], [1.0, 1.0, 1.0]])
    perm = rng.permutation(160)
    Y = (X @ A.T + [1.0, -2.0, 0.5, 3.0])[perm]
    truth = np.argsort(perm)
    mirror = np.concatenate([np.arange(80, 160), np.arange(80)])  # row of each row's image
    found = pair_unpaired(X, Y, mappings=Procrustes(), random_state=0)
    assert len(found.info["ambiguous"]) == 1
    other = found.info["ambiguous"][0]
    flipped = pair_unpaired(X, Y, mappings=Procrustes(), alignment=other, random_state=0)
    assert flipped.info["ambiguous"] == [0]
    got = {tuple(f.target_index[np.argsort(f.source_index)]) for f in (found, flipped)}
    assert got == {tuple(truth), tuple(truth[mirror])}


def test_tol_stops_a_stage_whose_residual_stalls():
    # Two independent samples of one shape: no exact partners, so some matches flip for
    # ever and, with tol=0, the stage runs all its rounds; with tol=0.5 it stops at the
    # first round that does not halve the residual (the second: a refit on its own
    # matches cannot halve it).
    rng = np.random.default_rng(3)
    A = np.array([[0.5, 0.1, 0.0], [0.0, 2.0, 0.3], [0.2, 0.0, -1.0], [1.0, 1.0, 1.0]])
    X, Y = _asymmetric_cloud(400, rng), _asymmetric_cloud(400, rng) @ A.T
    endless = pair_unpaired(X, Y, mappings=Procrustes(), tol=0.0, random_state=0)
    assert endless.info["stages"][0]["iterations"] == 20
    assert not endless.info["stages"][0]["converged"]
    early = pair_unpaired(X, Y, mappings=Procrustes(), tol=0.5, random_state=0)
    assert early.info["stages"][0]["iterations"] == 2 and early.info["stages"][0]["converged"]


def test_any_estimator_and_assignment(planted):
    X, Y, truth = planted
    found = pair_unpaired(
        X, Y, mappings=[LinearRegression()], matching="assignment", random_state=1
    )
    assert np.mean(found.target_index == truth[found.source_index]) == 1.0


@pytest.mark.parametrize("fit_matches", ["all", "mutual"])
def test_gp_last_stage_keeps_the_planted_matching(planted, fit_matches):
    # A GP-corrected PA as the last stage: the PA residual of an affine copy is zero, so
    # the correction is zero and the matching stays the planted one, whether the stage is
    # fitted on all matches or on the mutual nearest neighbours only.
    X, Y, truth = planted
    found = pair_unpaired(
        X,
        Y,
        mappings=[Procrustes(), LocalGPMapping(base="procrustes")],
        fit_matches=fit_matches,
        random_state=0,
    )
    np.testing.assert_array_equal(found.target_index[np.argsort(found.source_index)], truth)
    assert [st["mapping"] for st in found.info["stages"]] == ["Procrustes", "LocalGPMapping"]
    assert found.info["stages"][1]["converged"]


def test_soft_pairs_sum_to_one_and_are_deterministic(planted):
    X, Y, _ = planted
    a = pair_unpaired(X, Y, mappings=Procrustes(), soft=True, n_neighbors=4, random_state=5)
    b = pair_unpaired(X, Y, mappings=Procrustes(), soft=True, n_neighbors=4, random_state=5)
    assert len(a) == 4 * X.shape[0]
    np.testing.assert_allclose(np.bincount(a.source_index, weights=a.confidence), 1.0)
    np.testing.assert_array_equal(a.target_index, b.target_index)
    np.testing.assert_array_equal(a.confidence, b.confidence)


def test_threads_do_not_change_the_pairs(planted):
    # Each nearest-neighbour query is independent of the others, so threads split the
    # queries without changing any of them: the pairs and confidences are the same bits.
    X, Y, _ = planted
    one = pair_unpaired(X, Y, mappings=Procrustes(), soft=True, n_neighbors=3, random_state=2)
    two = pair_unpaired(
        X, Y, mappings=Procrustes(), soft=True, n_neighbors=3, n_jobs=2, random_state=2
    )
    np.testing.assert_array_equal(one.source_index, two.source_index)
    np.testing.assert_array_equal(one.target_index, two.target_index)
    np.testing.assert_array_equal(one.confidence, two.confidence)


def test_bad_input(planted):
    X, Y, _ = planted
    for n_jobs, error in ((0, ValueError), (-2, ValueError), (1.5, TypeError)):
        with pytest.raises(error, match="n_jobs"):
            pair_unpaired(X, Y, n_jobs=n_jobs)
    with pytest.raises(TypeError, match="every mapping"):
        pair_unpaired(X, Y, mappings=[object()])
    with pytest.raises(ValueError, match="matching"):
        pair_unpaired(X, Y, matching="greedy")
    with pytest.raises(ValueError):
        pair_unpaired(X[:1], Y)
    with pytest.raises(ValueError, match="fit_matches"):
        pair_unpaired(X, Y, fit_matches="best")
    with pytest.raises(TypeError, match="soft"):
        pair_unpaired(X, Y, soft="yes")
    for tol, error in ((-0.1, ValueError), (float("nan"), ValueError), ("0", TypeError)):
        with pytest.raises(error, match="tol"):
            pair_unpaired(X, Y, tol=tol)
    for alignment, error in ((-1, ValueError), (3, ValueError), (0.5, TypeError)):
        with pytest.raises(error, match="alignment"):
            pair_unpaired(X, Y, alignment=alignment)


def test_a_numpy_generator_is_accepted_and_deterministic(planted):
    # The docstring promises int, RandomState, Generator or None. The same Generator state
    # gives the same pairs, and the planted copy is recovered (as from the int seeds above).
    X, Y, truth = planted
    a, b = (
        pair_unpaired(X, Y, mappings=Procrustes(), random_state=np.random.default_rng(7))
        for _ in range(2)
    )
    np.testing.assert_array_equal(a.target_index, b.target_index)
    np.testing.assert_array_equal(a.confidence, b.confidence)
    np.testing.assert_array_equal(a.target_index[np.argsort(a.source_index)], truth)


def test_without_pot_the_error_names_the_extra(monkeypatch):
    import sys

    from local_procrustes.correspondence import _gromov

    monkeypatch.setitem(sys.modules, "ot", None)  # as if POT were not installed
    with pytest.raises(ImportError, match="optional extra 'correspondence'"):
        _gromov._ot()
