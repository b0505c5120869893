"""``lpa fit --source-robot``, ``lpa inspect`` and ``lpa export-urdf`` on a calibrated chain,
and the refusal of too few pairs (issues 23 and 24)."""

from __future__ import annotations

import numpy as np
import pytest

from local_procrustes import load
from local_procrustes.cli import main
from local_procrustes.io import write_table
from local_procrustes.robots import load_description

NAMES = [f"q{j}" for j in range(1, 7)] + ["x", "y", "z"]


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    d = tmp_path_factory.mktemp("chain")
    ur5, ur10 = load_description("ur5"), load_description("ur10")
    q = np.random.default_rng(0).uniform(-np.pi / 2, np.pi / 2, size=(540, 6))
    for stem, arm in (("ur5", ur5), ("ur10", ur10)):
        rows = np.column_stack([q, arm.fk(q)])
        write_table(d / f"pairs_{stem}.csv", rows[:40], NAMES)
        write_table(d / f"five_{stem}.csv", rows[:5], NAMES)
        write_table(d / f"test_{stem}.csv", rows[40:], NAMES)
    return d


def test_fit_with_the_source_robot_picks_the_calibrated_chain(tables, capsys):
    out = tables / "auto.npz"
    code = main(
        [
            "fit",
            str(tables / "pairs_ur5.csv"),
            str(tables / "pairs_ur10.csv"),
            "--source-robot",
            "ur5",
            "-o",
            str(out),
        ]
    )
    assert code == 0
    model = load(out)
    assert model.best_ in ("chain", "chain_gp")
    from local_procrustes.io import read_table

    Xs, _ = read_table(tables / "test_ur5.csv")
    Xt, _ = read_table(tables / "test_ur10.csv")
    # Noise-free rows of a serial chain: the calibrated chain is exact to the solver's tolerance
    # (issue 23's goal: <= 0.01 mm from 20 pairs); the GP defaults stay millimetres off at 40.
    err = np.linalg.norm(model.predict(Xs)[:, 6:] - Xt[:, 6:], axis=1)
    assert err.max() < 1e-5
    assert main(["inspect", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "chain" in printed and "rank" in printed
    urdf = tables / "ur10.urdf"
    assert main(["export-urdf", str(out), "-o", str(urdf)]) == 0
    assert urdf.read_text().lstrip().startswith("<?xml") or "<robot" in urdf.read_text()


def test_source_flags_need_a_method_that_uses_them(tables, capsys):
    out = tables / "pa.npz"
    code = main(
        [
            "fit",
            str(tables / "pairs_ur5.csv"),
            str(tables / "pairs_ur10.csv"),
            "--method",
            "pa",
            "--source-robot",
            "ur5",
            "-o",
            str(out),
        ]
    )
    assert code == 2 and not out.exists()
    assert "need --method auto or one of chain, chain_gp" in capsys.readouterr().err


def test_five_pairs_of_nine_columns_are_refused_and_nothing_is_written(tables, capsys):
    out = tables / "five.npz"
    code = main(
        ["fit", str(tables / "five_ur5.csv"), str(tables / "five_ur10.csv"), "-o", str(out)]
    )
    assert code == 2 and not out.exists()
    err = capsys.readouterr().err
    # An affine map from 9 columns has 10 unknowns a target column.
    assert "needs at least 10 pairs" in err and "got 5" in err and len(err.splitlines()) == 1


@pytest.mark.parametrize("method", ["chain", "auto"])
def test_suggest_on_a_saved_chain_and_auto_chain_model(tables, tmp_path, method, capsys):
    """``lpa suggest`` end to end: the calibrated chain's I-optimal picks (issue 24)."""
    from local_procrustes.io import read_table
    from local_procrustes.mappings import ChainMapping
    from local_procrustes.mappings.selection import suggest

    noisy = tmp_path / "noisy_ur10.csv"  # 0.5 mm on the positions: a calibration to improve
    rows, _ = read_table(tables / "pairs_ur10.csv")
    rows[:, 6:] += 5e-4 * np.random.default_rng(7).normal(size=(len(rows), 3))
    write_table(noisy, rows, NAMES)
    out = tmp_path / f"{method}.npz"
    fit = ["fit", str(tables / "pairs_ur5.csv"), str(noisy), "--source-robot", "ur5", "-o"]
    assert main([*fit, str(out), "--method", method]) == 0
    capsys.readouterr()
    candidates = tables / "test_ur5.csv"
    assert main(["suggest", str(out), str(candidates), "-n", "5"]) == 0
    printed = [int(v) for v in capsys.readouterr().out.split()]
    model = load(out)
    chain = model if method == "chain" else model.estimator_
    assert isinstance(chain, ChainMapping)
    X, _ = read_table(candidates)
    assert printed == suggest(model, X, 5).tolist() and len(set(printed)) == 5
    picks = tmp_path / "picks.csv"
    assert main(["suggest", str(out), str(candidates), "-n", "3", "-o", str(picks)]) == 0
    table, names = read_table(picks)
    assert names[0] == "index" and table[:, 0].astype(int).tolist() == printed[:3]
    np.testing.assert_array_equal(table[:, 1:], X[printed[:3]])
