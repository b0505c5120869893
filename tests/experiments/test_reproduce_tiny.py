"""Each experiment end to end at its tiny scale: rows, CSV, figures, report."""

import csv

import numpy as np
import pytest

from local_procrustes import experiments
from local_procrustes.cli import main
from local_procrustes.report import rows_to_csv
from local_procrustes.runner import LEADING_COLUMNS

FIGURES = {
    "twolink": {"fig3_errors", "fig4_error_maps", "fig5_transferred_points"},
    "linksweep": {"fig6_link_sweep"},
    "threedof": {"fig7_mapping", "fig8_model"},
    "trajectory": {"fig9_source_trajectory", "fig10_target_trajectory", "fig10b_trajectory_error"},
}


def test_registry_lists_every_experiment():
    assert set(FIGURES) <= set(experiments.names())
    for name in FIGURES:
        module = experiments.get(name)
        assert set(experiments.SCALE_NAMES) <= set(module.SCALES)
        assert module.SCALES["paper"].n_runs >= module.SCALES["quick"].n_runs


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_end_to_end(name, tmp_path, capsys):
    assert main(["reproduce", name, "--scale", "tiny", "--out", str(tmp_path), "--quiet"]) == 0
    folder = tmp_path / name
    assert f"report: {folder / 'report.md'}" in capsys.readouterr().out
    with open(folder / "results.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        rows = list(reader)
    assert tuple(reader.fieldnames[: len(LEADING_COLUMNS)]) == LEADING_COLUMNS
    assert rows and {r["experiment"] for r in rows} == {name}
    assert {"pa", "lpa"} <= {r["method"] for r in rows}
    pngs = {p.stem for p in folder.glob("*.png")}
    assert FIGURES[name] <= pngs
    for png in folder.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (folder / "report.md").read_text()
    assert "| paper claim | measured here | holds? |" in report
    for stem in FIGURES[name]:
        assert f"({stem}.png)" in report


@pytest.mark.parametrize("name", ["twolink", "linksweep"])
def test_run_is_pure(name):
    module = experiments.get(name)
    config = experiments.config_for(name, "tiny", {"n_runs": 1})
    # Compared as CSV text: NaN cells compare equal there. Another seed must change the
    # rows, or the equality would hold for a run that ignores its seed.
    rows = rows_to_csv(module.run(config, 11))
    assert rows_to_csv(module.run(config, 11)) == rows
    assert rows_to_csv(module.run(config, 12)) != rows


def test_linksweep_errors_vanish_on_the_equal_ratio_line():
    # Where L1/L2 agree the target is a scaled copy of the source: the relation is exactly
    # linear, so PA (and LPA, which then keeps one cluster) map it to rounding error.
    module = experiments.get("linksweep")
    rows = module.run(module.SCALES["tiny"], 0)
    on_line = [r for r in rows if abs(r["log_ratio"]) < 1e-9 and r["method"] in ("pa", "lpa")]
    assert len(on_line) == 2  # the 0.6/0.5 arm, PA and LPA
    assert max(r["mapping_rmse"] for r in on_line) < 1e-9
    off = [r for r in rows if abs(r["log_ratio"]) > 0.1 and r["method"] == "pa"]
    assert min(r["mapping_rmse_x"] for r in off) > 1e-4


def test_twolink_artefacts_are_consistent():
    module = experiments.get("twolink")
    config = module.SCALES["tiny"]
    arts = module.artefacts(config, 5)
    n = config.n_source
    assert arts["x_source"].shape == arts["x_target"].shape == (n, 2)
    assert arts["err_pa"].shape == arts["err_lpa"].shape == (n,)
    np.testing.assert_allclose(
        arts["err_lpa"], np.linalg.norm(arts["x_lpa"] - arts["x_target"], axis=1)
    )
    k = arts["ellipse_source_means"].shape[0]
    assert arts["ellipse_source_covs"].shape == (k, 2, 2)
    assert arts["ellipse_target_covs"].shape == (k, 2, 2)
