import csv
import io
import math

import pytest

from local_procrustes import experiments
from local_procrustes.experiments import Claim
from local_procrustes.report import (
    build_report,
    claims_table,
    read_results_csv,
    rows_to_csv,
    save_experiment,
    summary_table,
    write_results_csv,
)
from local_procrustes.runner import LEADING_COLUMNS, ExperimentResult

SIZES = (25, 50, 100, 200, 400, 800, 1600)


def _twolink_rows(lpa_model, nt_model, pa_model, gt=0.0061, n_runs=2):
    """Synthetic rows of the 2-link experiment, the model RMSE of each method given per size."""
    rows = []
    for run in range(n_runs):
        for i, n in enumerate(SIZES):
            for method, model in (("lpa", lpa_model), ("no_transfer", nt_model), ("pa", pa_model)):
                mapping = {"lpa": 0.02 / (i + 1), "pa": 0.03 - 0.001 * min(i, 2)}.get(method)
                rows.append(
                    {
                        "experiment": "twolink",
                        "method": method,
                        "n_train": n,
                        "run": run,
                        "seed": run,
                        "mapping_rmse": mapping,
                        "model_rmse": model[i],
                        "success_rate": 0.5,
                    }
                )
        for method in ("ground_truth", "ground_truth_tuned"):
            value = gt if method == "ground_truth" else 0.0014
            rows.append(
                {"experiment": "twolink", "method": method, "n_train": 10_000, "run": run}
                | {"seed": run, "model_rmse": value, "success_rate": 0.9}
            )
    return rows


def _claims(rows):
    # Through a CSV round trip, as build_report does.
    text = rows_to_csv(rows)
    return {
        c.claim: c
        for c in experiments.get("twolink").claims(list(csv.DictReader(io.StringIO(text))))
    }


# Synthetic model RMSEs (m) per size of SIZES, shaped like the paper's Fig. 3 (Sec. IV-A): LPA
# within 10 % of the 6.1 mm ground truth from N = 200, no transfer only above 1000, PA flat.
LPA_GOOD = (0.03, 0.012, 0.0075, 0.0064, 0.0063, 0.0062, 0.0062)
NT = (0.08, 0.026, 0.013, 0.0097, 0.0085, 0.0078, 0.0070)
PA = (0.036, 0.029, 0.028, 0.027, 0.025, 0.023, 0.020)


def test_twolink_claims_hold_on_paper_like_rows():
    claims = _claims(_twolink_rows(LPA_GOOD, NT, PA))
    reach = claims["LPA reaches the ground-truth model at about 200 points"]
    assert reach.holds is True and "N = 200" in reach.measured
    assert claims["without transfer, not until well over 1000 points"].holds is True
    assert claims["PA converges to a much poorer model"].holds is True
    assert claims["LPA offers a more accurate transfer of data than PA"].holds is True
    gt = claims["LWPR ground-truth model on 10 000 target points: RMSE 0.0061 m"]
    # The rows' gt=0.0061 and ground_truth_tuned=0.0014, printed in mm.
    assert gt.holds is True and "6.10 mm" in gt.measured and "1.40 mm" in gt.measured


def test_twolink_claims_fail_with_the_numbers():
    # LPA never gets within 10 % of ground truth, no transfer gets there at 400 points.
    lpa_bad = tuple(v * 1.5 for v in LPA_GOOD)
    nt_fast = (0.08, 0.026, 0.013, 0.0097, 0.0064, 0.0063, 0.0062)
    claims = _claims(_twolink_rows(lpa_bad, nt_fast, PA))
    reach = claims["LPA reaches the ground-truth model at about 200 points"]
    assert reach.holds is False
    # 9.30 mm = 1.5 x LPA_GOOD's best 6.2 mm, the closest lpa_bad gets.
    assert "never within 10 %" in reach.measured and "9.30 mm" in reach.measured
    no_tr = claims["without transfer, not until well over 1000 points"]
    assert no_tr.holds is False and "N = 400" in no_tr.measured
    assert (
        _claims(_twolink_rows(LPA_GOOD, NT, PA, gt=0.02))[
            "LWPR ground-truth model on 10 000 target points: RMSE 0.0061 m"
        ].holds
        is False
    )


def test_claims_table_marks_failures():
    table = claims_table(
        [Claim("a", "1 mm", True), Claim("b", "9 mm", False), Claim("c", "n/a", None)]
    )
    lines = table.splitlines()
    assert lines[0] == "| paper claim | measured here | holds? |"
    assert lines[2:] == ["| a | 1 mm | yes |", "| b | 9 mm | **no** |", "| c | n/a | undecided |"]


def test_csv_round_trip(tmp_path):
    rows = [
        {"method": "pa", "n_train": 25, "run": 0, "seed": 1, "experiment": "x", "extra": 0.1},
        {
            "method": "lpa",
            "n_train": 25,
            "run": 0,
            "seed": 1,
            "experiment": "x",
            "model_rmse": None,
        },
        {
            "method": "lpa",
            "n_train": 50,
            "run": 1,
            "seed": 2,
            "experiment": "x",
            "mapping_rmse": 1 / 3,
        },
    ]
    path = write_results_csv(rows, tmp_path / "results.csv")
    back = read_results_csv(path)
    assert list(back[0])[: len(LEADING_COLUMNS)] == list(LEADING_COLUMNS)
    assert back[0]["extra"] == "0.1" and back[1]["extra"] == ""
    assert back[1]["model_rmse"] == ""
    assert float(back[2]["mapping_rmse"]) == 1 / 3  # repr round-trips exactly
    assert not list(tmp_path.glob(".*.tmp"))


def test_summary_table_means_over_runs():
    rows = _twolink_rows(LPA_GOOD, NT, PA)
    table = summary_table(rows)
    assert "| lpa | 200 |" in table
    line = next(x for x in table.splitlines() if x.startswith("| lpa | 200 |"))
    assert "0.0064" in line  # LPA_GOOD at N = 200, the same in both runs


def test_report_is_rebuilt_from_saved_files_only(tmp_path):
    rows = _twolink_rows(LPA_GOOD, NT, PA)
    config = experiments.config_for("twolink", "tiny")
    result = ExperimentResult("twolink", config, rows, None, 0, 2)
    folder = save_experiment(result, tmp_path, base_seed=0, scale="tiny")
    del result, rows
    report = build_report("twolink", folder)
    text = report.read_text()
    assert "| LPA reaches the ground-truth model at about 200 points |" in text
    assert (folder / "fig3_errors.png").exists()
    assert not (folder / "fig4_error_maps.png").exists()  # no artefacts saved, no maps
    assert "`tiny`" in text
    # The saved rows are the rows given: LPA's model errors come back as written.
    saved = read_results_csv(folder / "results.csv")
    assert {float(r["model_rmse"]) for r in saved if r["method"] == "lpa"} == set(LPA_GOOD)


@pytest.mark.parametrize("holds", [True, False])
def test_linksweep_equal_ratio_claim(holds):
    rows = []
    for l1, l2 in ((0.6, 0.5), (0.3, 0.5), (1.2, 0.3)):
        log_ratio = math.log((l1 / l2) / 1.2)
        for method in ("no_transfer", "pa", "lpa"):
            on = abs(log_ratio) < 1e-9
            err = (1e-15 if holds else 1e-3) if on else (0.03 if method == "pa" else 0.005)
            rows.append(
                {"method": method, "target_l1": l1, "target_l2": l2, "log_ratio": log_ratio}
                | {"d_l1": l1 - 0.3, "d_l2": l2 - 0.25, "mapping_rmse_x": err}
                | {"model_rmse": 0.002 if on else 0.009 if method != "no_transfer" else 0.02}
            )
    claims = experiments.get("linksweep").claims(rows)
    vanish = claims[0]
    assert vanish.claim.startswith("mapping error of PA and LPA vanishes")
    assert vanish.holds is holds
    assert "1 arm(s)" in vanish.measured
