"""The unpaired refinement's parts: the clouds' standardisation, the matching, the alternation."""

import numpy as np
import pytest

from local_procrustes import Procrustes
from local_procrustes.correspondence._refinement import (
    Alternation,
    Cloud,
    Matcher,
    RefineOptions,
    refine,
)


def test_the_tree_and_the_mapped_rows_share_one_standardisation():
    # A column that barely moves has its scale floored at a tenth of the widest; the
    # k-d tree's rows and every mapped row must be standardised with that same scale,
    # or the nearest neighbours are taken in two different spaces.
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.uniform(-3, 3, 200), rng.uniform(-0.01, 0.01, 200)])
    cloud = Cloud(X)
    assert cloud.scale[1] == 0.1 * cloud.scale[0]
    np.testing.assert_allclose(cloud.Z, cloud.standardise(X), rtol=0, atol=1e-15)
    j, _ = Matcher(cloud, "nearest", 200).forward(cloud.standardise(X))
    np.testing.assert_array_equal(j, np.arange(200))


def test_assignment_and_nearest_agree_on_a_permuted_copy():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(60, 3))
    perm = rng.permutation(60)
    target = Cloud(X[perm])
    Y = target.standardise(X)
    for matching in ("nearest", "assignment"):
        j, d2 = Matcher(target, matching, 60).forward(Y)
        np.testing.assert_array_equal(j, np.argsort(perm))
        np.testing.assert_allclose(d2, 0.0, atol=1e-24)


def test_refine_recovers_an_affine_copy_from_rough_pairs():
    # Start from pairs with a tenth of the rows mismatched: the alternation fits PA on
    # them, re-matches every row in the mapped space and ends on the exact partners,
    # because the affine map explains the copy exactly (residual 0, matches fixed).
    rng = np.random.default_rng(2)
    X = rng.uniform(size=(300, 3)) ** [1.0, 2.0, 3.0]
    A = np.array([[2.0, 0.3, 0.0], [0.0, 1.0, -0.5], [0.4, 0.0, 1.5]])
    perm = rng.permutation(300)
    Y = (X @ A.T + 1.0)[perm]
    truth = np.argsort(perm)
    rough = truth.copy()
    wrong = rng.choice(300, size=30, replace=False)
    rough[wrong] = rng.integers(0, 300, size=30)
    source, target = Cloud(X), Cloud(Y)
    problem = Alternation(source, target, Matcher(target, "nearest", 300), np.arange(300))
    options = RefineOptions(max_iter=20, tol=1e-3)
    first = refine(Procrustes(), problem, options, first_pairs=(X, Y[rough]))
    np.testing.assert_array_equal(first.matches[0], truth)
    # Stopped by the matches, not the cap.
    assert first.converged and first.n_iter < 20 and first.residual < 1e-20
    # A later stage starts from those matches: already exact, one round confirms them.
    again = refine(Procrustes(), problem, options, matches=first.matches)
    np.testing.assert_array_equal(again.matches[0], truth)
    assert again.n_iter == 1 and again.converged
    with pytest.raises(ValueError, match="exactly one of first_pairs and matches"):
        refine(Procrustes(), problem, options)
