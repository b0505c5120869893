"""transfer.support_gate: one support gate for every mapping with a support score."""

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor

from local_procrustes import LocalProcrustes, Procrustes
from local_procrustes.datasets import paired_samples
from local_procrustes.mappings import AutoMapping, LocalGPMapping
from local_procrustes.robots import planar_2link
from local_procrustes.transfer import support_gate, transfer_and_evaluate

SOURCE, TARGET = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)


@pytest.fixture(scope="module")
def half():
    """Pairs on theta1 < pi/4 only; source rows over the whole workspace."""
    Zs, Zt = paired_samples(SOURCE, TARGET, 300, random_state=4)
    inside = Zs[:, 0] < np.pi / 4
    data_s, _ = paired_samples(SOURCE, TARGET, 1000, random_state=5)
    return Zs[inside][:80], Zt[inside][:80], data_s


@pytest.mark.parametrize(
    "mapping",
    [LocalProcrustes(latent_dim=3, n_min=7, random_state=0), LocalGPMapping(random_state=0)],
    ids=["lpa", "gp"],
)
def test_the_gate_is_the_mappings_own_rule(half, mapping):
    pairs_s, pairs_t, data_s = half
    est = mapping.fit(pairs_s, pairs_t)
    gate = support_gate(est, data_s, 0.05)
    scores = est.support(data_s).log_likelihood
    assert gate.threshold == est.support_threshold(0.05)
    np.testing.assert_array_equal(gate.log_likelihood, scores)
    np.testing.assert_array_equal(gate.keep, scores >= gate.threshold)
    far = data_s[:, 0] > np.pi / 4 + 0.5  # well outside the pairs
    assert gate.keep.any() and not gate.keep[far].any()
    by_value = support_gate(est, data_s, log_likelihood=gate.threshold)
    np.testing.assert_array_equal(by_value.keep, gate.keep)


def test_the_pipeline_gates_a_gp_mapping_as_the_cli_does(half):
    # The library gated LPA only before (a GP mapping raised); lpa transfer gated both.
    pairs_s, pairs_t, data_s = half
    q_test = SOURCE.sample(50, random_state=6)
    result = transfer_and_evaluate(
        LocalGPMapping(random_state=0),
        data_s,
        pairs_s,
        pairs_t,
        q_test,
        TARGET.fk(q_test),
        n_joints=2,
        learner=KNeighborsRegressor(n_neighbors=3),
        min_support=0.05,
    )
    est = LocalGPMapping(random_state=0).fit(pairs_s, pairs_t)
    assert result.kept_fraction == pytest.approx(np.mean(support_gate(est, data_s, 0.05).keep))
    assert 0 < result.kept_fraction < 1


def test_bad_gates_are_refused(half):
    pairs_s, pairs_t, data_s = half
    lpa = LocalProcrustes(latent_dim=3, n_min=7, random_state=0).fit(pairs_s, pairs_t)
    with pytest.raises(ValueError, match="Procrustes has none"):
        support_gate(Procrustes().fit(pairs_s, pairs_t), data_s, 0.05)
    with pytest.raises(ValueError, match="exactly one of quantile and log_likelihood"):
        support_gate(lpa, data_s)
    with pytest.raises(ValueError, match="exactly one of quantile and log_likelihood"):
        support_gate(lpa, data_s, 0.05, log_likelihood=-3.0)
    with pytest.raises(ValueError, match="log_likelihood must be finite"):
        support_gate(lpa, data_s, log_likelihood=float("nan"))
    with pytest.raises(ValueError, match="quantile must be <= 1"):
        support_gate(lpa, data_s, 1.5)


def test_auto_gates_only_when_its_pick_has_a_support_score(half):
    pairs_s, pairs_t, data_s = half
    auto = AutoMapping(candidates=("pa",), random_state=0).fit(pairs_s, pairs_t)
    assert not auto.has_support
    with pytest.raises(ValueError, match="AutoMapping has none"):
        support_gate(auto, data_s, 0.05)
