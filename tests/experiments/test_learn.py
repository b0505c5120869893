"""The main-path experiment: pairs -> the target's model, with a verdict (issue 24)."""

from __future__ import annotations

import math

import pytest

from local_procrustes.experiments import learn


@pytest.fixture(scope="module")
def rows():
    return learn.run(learn.SCALES["tiny"], seed=0)


def test_rows_score_both_models_and_keep_the_one_the_verdict_names(rows):
    assert [r["n_target"] for r in rows] == list(learn.SCALES["tiny"].sizes)
    for r in rows:
        chosen = r["heldout_transfer"] if r["kept"] == "transfer" else r["heldout_target_only"]
        assert r["heldout_kept"] == chosen
        # The verdict keeps the model with the lower k-fold error.
        assert (r["kept"] == "transfer") == (r["cv_transfer"] < r["cv_target_only"])
        assert r["factor"] == pytest.approx(r["cv_target_only"] / r["cv_transfer"])
        assert all(math.isfinite(r[c]) and r[c] > 0 for c in learn.SUMMARY_COLUMNS)


def test_transfer_pays_on_the_ur_pair_with_few_samples(rows):
    # UR5 -> UR10 with the same commands: a few pairs correct the UR5's log to well under the
    # error of a GP on 12 UR10 rows spread over +-90 degrees of six joints (BENCHMARKS.md,
    # "Real arms": the transferred rows are millimetre-accurate from 100 pairs).
    first = rows[0]
    assert first["kept"] == "transfer"
    assert first["heldout_transfer"] < 0.5 * first["heldout_target_only"]


def _row(n, transfer, target_only, kept):
    return {
        "pair": "a_b",
        "n_target": n,
        "heldout_transfer": transfer,
        "heldout_target_only": target_only,
        "heldout_kept": transfer if kept == "transfer" else target_only,
        "kept": kept,
    }


def test_claim_holds_only_when_the_kept_model_is_within_five_percent():
    good = [_row(10, 1.0, 2.0, "transfer"), _row(20, 1.02, 1.0, "transfer")]
    bad = [_row(10, 1.0, 2.0, "target_only")]
    (claim,) = learn.claims(good, None)
    assert claim.holds is True and "1.020" in claim.measured
    (claim,) = learn.claims(bad, None)
    assert claim.holds is False and "2.000" in claim.measured


def test_rows_make_a_report_table(rows):
    from local_procrustes.report import summary_table

    # The runner adds the run and seed columns to the rows of run().
    table = summary_table([{**r, "run": 0, "seed": 0} for r in rows], learn.SUMMARY_COLUMNS)
    assert "ur5_ur10" in table and str(learn.SCALES["tiny"].sizes[0]) in table
