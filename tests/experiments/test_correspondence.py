"""The correspondence experiment at its tiny scale: rows, claims, figures, and purity."""

import math

import numpy as np
import pytest

from local_procrustes import experiments
from local_procrustes.report import rows_to_csv

# pair_seconds is the one column a seed does not decide (wall clock).
_CLOCK = "pair_seconds"


@pytest.fixture(scope="module")
def tiny():
    module = experiments.get("correspondence")
    return module, module.run(module.SCALES["tiny"], 3)


def test_tiny_run_rows_claims_and_figures(tiny, tmp_path):
    module, rows = tiny
    config = module.SCALES["tiny"]
    kinds = {(r["pairing"], r["kind"], r["mapping"]) for r in rows}
    for pairing in config.pairings:
        for mapping in config.mappings:
            assert (pairing, "found", mapping) in kinds and (pairing, "true", mapping) in kinds
    assert ("unpaired", "oracle", "pa") in kinds and ("time", "oracle", "gp") in kinds
    for row in rows:
        assert row["mapping_rmse"] >= row["mapping_rmse_x"] >= 0
        assert 0 <= row["share_correct"] <= 1 and 0 < row["fraction_source"] <= 1
    # Noise-free logs of one task: DTW pairs lie on the true path (share 1), and planted
    # task-space partners are found exactly.
    for pairing in ("time", "task"):
        found = [r for r in rows if r["pairing"] == pairing and r["kind"] == "found"]
        assert min(r["share_correct"] for r in found) == 1.0
    paths = module.figures(rows, None, tmp_path)
    assert {p.stem for p in paths} == {"correspondence_ratios", "correspondence_share_correct"}
    # tiny runs only N = 150: claims at N = 1000 are absent rather than wrong.
    assert module.claims(rows) == []


def test_run_is_pure(tiny):
    module, rows = tiny
    again = module.run(module.SCALES["tiny"], 3)
    strip = [[{k: v for k, v in r.items() if k != _CLOCK} for r in rs] for rs in (rows, again)]
    assert rows_to_csv(strip[0]) == rows_to_csv(strip[1])


def test_ratio_against_true_pairs():
    module = experiments.get("correspondence")
    base = {"setup": "s", "pairing": "time", "n_train": "1000", "noise": "0.0"}
    rows = [
        {**base, "kind": "found", "mapping": "pa", "mapping_rmse": "2.0"},
        {**base, "kind": "true", "mapping": "pa", "mapping_rmse": "1.0"},
        {**base, "kind": "found", "mapping": "lpa", "mapping_rmse": "0.3"},
        {**base, "kind": "true", "mapping": "lpa", "mapping_rmse": "0.2"},
    ]
    # The better mapping on each side: 0.3 / 0.2.
    assert math.isclose(module.ratio(rows, "s", "time", 1000, 0.0), 1.5)
    assert math.isclose(module.ratio(rows, "s", "time", 1000, 0.0, mapping="pa"), 2.0)
    claim = module.claims(rows)[0]
    assert claim.holds is False and "1.50x" in claim.measured
    assert np.isnan(module.ratio(rows, "s", "task", 1000, 0.0))
