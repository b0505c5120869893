"""The goal-babbling experiment (`lpa reproduce babbling`) at its tiny scale."""

import csv
import dataclasses
import math

from local_procrustes.cli import main
from local_procrustes.experiments import babbling


def test_end_to_end_tiny(tmp_path, capsys):
    assert (
        main(["reproduce", "babbling", "--scale", "tiny", "--out", str(tmp_path), "--quiet"]) == 0
    )
    folder = tmp_path / "babbling"
    assert f"report: {folder / 'report.md'}" in capsys.readouterr().out
    with open(folder / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for column in ("setup", "method", "n_samples", "run", "seed", "reaching_rate", "mean_error"):
        assert column in rows[0]
    config = babbling.SCALES["tiny"]
    assert {r["method"] for r in rows} == set(config.methods)
    for r in rows:
        assert 0.0 <= float(r["reaching_rate"]) <= 1.0
        assert math.isfinite(float(r["mean_error"]))
    # Transfer rows follow scratch's until T: the same samples.
    scratch = {r["n_samples"]: r["reaching_rate"] for r in rows if r["method"] == "scratch"}
    for r in rows:
        if r["method"] == "pa" and int(r["n_samples"]) < config.transfer_after:
            assert r["reaching_rate"] == scratch[r["n_samples"]]
    assert (folder / "reaching_rate.png").is_file()
    assert "| paper claim | measured here | holds? |" in (folder / "report.md").read_text()


def test_run_is_pure():
    config = dataclasses.replace(
        babbling.SCALES["tiny"], methods=("scratch", "pa", "motor"), n_samples_planar=250
    )
    assert babbling.run(config, 7) == babbling.run(config, 7)
