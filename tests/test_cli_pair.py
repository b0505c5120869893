"""`lpa pair` and `lpa fit --pairs` end to end, with the bad-input rules of the other commands."""

import csv

import numpy as np
import pytest

from local_procrustes.cli import main
from local_procrustes.io import read_table, write_table


def _logs(tmp_path, rng):
    # Two logs of one task: the target log is a shuffled, noisy copy of the source's
    # positions with a joint column of its own.
    x = rng.uniform(0, 1, size=(120, 2))
    perm = rng.permutation(120)
    src = np.column_stack([x, x[:, 0] + x[:, 1]])
    tgt = np.column_stack([x[perm] + rng.normal(scale=1e-4, size=(120, 2)), 2 * x[perm, 0]])
    write_table(tmp_path / "s.csv", src, ["x", "y", "q_s"])
    write_table(tmp_path / "t.csv", tgt, ["x", "y", "q_t"])
    return np.argsort(perm)


def _pairs(path, positions=False):
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    extra = ["source_position", "target_position"] if positions else []
    assert rows[0] == ["source_row", "target_row", "confidence", *extra]
    return np.array(rows[1:], dtype=float)


def test_pair_by_task_then_fit(tmp_path, capsys):
    truth = _logs(tmp_path, np.random.default_rng(0))
    out = tmp_path / "pairs.csv"
    args = ["pair", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--by", "task"]
    assert main([*args, "--tol", "0.01", "-o", str(out)]) == 0
    assert "source rows" in capsys.readouterr().out
    pairs = _pairs(out)
    i, j = pairs[:, 0].astype(int), pairs[:, 1].astype(int)
    assert len(i) >= 110
    np.testing.assert_array_equal(j, truth[i])  # the default --match is x,y (shared names)
    model = tmp_path / "m.npz"
    fit = ["fit", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--method", "pa"]
    assert main([*fit, "--pairs", str(out), "-o", str(model)]) == 0
    assert f"on {len(i)} pairs" in capsys.readouterr().out


def test_pair_by_time_with_match(tmp_path):
    s = np.linspace(0, 1, 80)
    src = np.column_stack([np.cos(3 * s), np.sin(2 * s)])
    s2 = np.linspace(0, 1, 100) ** 1.3
    tgt = np.column_stack([np.cos(3 * s2), np.sin(2 * s2), s2])
    write_table(tmp_path / "a.csv", src, ["u", "v"])
    write_table(tmp_path / "b.csv", tgt, ["p", "q", "r"])
    out = tmp_path / "p.csv"
    argv = ["pair", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--by", "time"]
    assert main([*argv, "--match", "u,v:p,q", "--max-offset", "0", "-o", str(out)]) == 0
    pairs = _pairs(out, positions=True)
    gap = np.abs(s[pairs[:, 0].astype(int)] - s2[pairs[:, 1].astype(int)])
    assert gap.max() <= 1.3 * 2 / 79  # within a sample spacing (times the warp's slope)
    np.testing.assert_array_equal(pairs[:, 3], pairs[:, 0])  # the sparser log: whole rows
    assert np.all(np.abs(pairs[:, 4] - pairs[:, 1]) <= 1.0)
    assert main([*argv, "--match", "u,v:p,q", "--no-interpolate", "-o", str(out)]) == 0
    _pairs(out)  # three columns


def test_fit_reads_sub_sample_positions(tmp_path, capsys):
    # The target log holds the source's signal at other instants plus a linear function of
    # it; PA on the interpolated rows is exact up to the interpolation error (~1e-9 here,
    # a quintic at spacing 1/130 of this smooth path), on whole rows half a sample off.
    s = np.linspace(0, 1, 100)
    src = np.column_stack([np.cos(3 * s), np.sin(2 * s)])
    s2 = np.linspace(0, 1, 130) ** 1.2
    sig = np.column_stack([np.cos(3 * s2), np.sin(2 * s2)])
    tgt = np.column_stack([sig, sig @ np.array([[2.0, 0.5], [-1.0, 1.5]]) + 0.3])
    write_table(tmp_path / "a.csv", src, ["x", "y"])
    write_table(tmp_path / "b.csv", tgt, ["x", "y", "p", "q"])
    rmse = {}
    for flag in ([], ["--no-interpolate"]):
        out = tmp_path / "p.csv"
        argv = ["pair", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--by", "time"]
        assert main([*argv, "--max-offset", "0", *flag, "-o", str(out)]) == 0
        fit = ["fit", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--method", "pa"]
        capsys.readouterr()
        assert main([*fit, "--pairs", str(out), "-o", str(tmp_path / "m.npz")]) == 0
        text = capsys.readouterr().out
        rmse[bool(flag)] = float(text.split("training RMSE ")[1].split(";")[0])
    assert rmse[False] < 1e-6 < 1e-3 < rmse[True]


def test_fit_rejects_positions_outside_the_table(tmp_path, capsys):
    _logs(tmp_path, np.random.default_rng(0))
    names = ["source_row", "target_row", "confidence", "source_position", "target_position"]
    write_table(tmp_path / "pairs.csv", np.array([[0, 1, 1.0, 0.0, 119.5]]), names)
    model = tmp_path / "m.npz"
    argv = ["fit", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--pairs"]
    assert main([*argv, str(tmp_path / "pairs.csv"), "-o", str(model)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lpa fit: ") and "target_position 119.5 is outside" in err
    assert err.count("\n") == 1 and not model.exists()


def test_pair_unpaired_writes_one_pair_a_source_row(tmp_path):
    rng = np.random.default_rng(2)
    write_table(tmp_path / "s.csv", rng.normal(size=(40, 3)), ["a", "b", "c"])
    write_table(tmp_path / "t.csv", rng.normal(size=(50, 2)), ["d", "e"])
    out = tmp_path / "p.csv"
    argv = ["pair", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--by", "unpaired"]
    assert main([*argv, "-o", str(out)]) == 0
    pairs = _pairs(out)
    np.testing.assert_array_equal(pairs[:, 0], np.arange(40))
    assert np.all((pairs[:, 1] >= 0) & (pairs[:, 1] < 50))
    # Threads of the neighbour queries: the same file.
    threaded = tmp_path / "p2.csv"
    assert main([*argv, "--jobs", "2", "-o", str(threaded)]) == 0
    assert threaded.read_bytes() == out.read_bytes()


def test_pair_unpaired_warns_of_a_mirror_and_writes_either_alignment(tmp_path, capsys):
    # Rows and their mirror images (c -> -c), and an affine copy: two alignments fit
    # exactly. The command says so on stderr (exit 0) and --alignment writes the other.
    rng = np.random.default_rng(4)
    u = rng.uniform(size=60)
    half = np.column_stack([2 * u**2, 0.5 * rng.uniform(-1, 1, 60) + 1.2 * u**4, 0.05 + u])
    X = np.vstack([half, half * [1.0, 1.0, -1.0]])
    write_table(tmp_path / "s.csv", X, ["a", "b", "c"])
    write_table(
        tmp_path / "t.csv",
        X[rng.permutation(120)] @ [[0.5, 0, 1], [0, 2, 0], [1, 0, 0]],
        ["d", "e", "f"],
    )
    argv = ["pair", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--by", "unpaired"]
    assert main([*argv, "-o", str(tmp_path / "p0.csv")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("lpa pair: warning: ") and err.count("\n") == 1
    other = err.split("--alignment ")[1].split()[0]
    assert main([*argv, "--alignment", other, "-o", str(tmp_path / "p1.csv")]) == 0
    assert "--alignment 0" in capsys.readouterr().err
    p0, p1 = _pairs(tmp_path / "p0.csv"), _pairs(tmp_path / "p1.csv")
    np.testing.assert_array_equal(p0[:, 0], p1[:, 0])
    assert np.all(p0[:, 1] != p1[:, 1])  # no row of c = 0: every row pairs differently
    assert main([*argv, "--alignment", "3", "-o", str(tmp_path / "p3.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("lpa pair: ") and "alignment" in err and err.count("\n") == 1
    assert not (tmp_path / "p3.csv").exists()


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--by", "task"], "--tol"),
        (["--by", "task", "--tol", "-1"], "tol"),
        (["--by", "time", "--match", "x,y"], "S_COLS:T_COLS"),
        (["--by", "time", "--match", "x,y:x"], "as many"),
        (["--by", "time", "--match", "x,nope:x,y"], "nope"),
        (["--by", "unpaired", "--match", "x:x"], "--match is for"),
        (["--by", "task", "--tol", "1", "--source-columns", "q_s"], "no column names in common"),
    ],
)
def test_pair_bad_input(tmp_path, capsys, extra, message):
    _logs(tmp_path, np.random.default_rng(1))
    out = tmp_path / "pairs.csv"
    argv = ["pair", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), *extra, "-o", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("lpa pair: ") and message in err and err.count("\n") == 1
    assert not out.exists()


def test_pair_missing_file(tmp_path, capsys):
    out = tmp_path / "p.csv"
    argv = ["pair", str(tmp_path / "no.csv"), str(tmp_path / "no.csv"), "--by", "time"]
    assert main([*argv, "-o", str(out)]) == 2
    assert "no data file" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([[0, 200, 1.0]], "outside"),
        ([[-1, 0, 1.0]], "outside"),
        ([[0.5, 1, 1.0]], "whole numbers"),
    ],
)
def test_fit_bad_pairs(tmp_path, capsys, rows, message):
    _logs(tmp_path, np.random.default_rng(0))
    write_table(tmp_path / "pairs.csv", np.array(rows), ["source_row", "target_row", "confidence"])
    model = tmp_path / "m.npz"
    argv = ["fit", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--pairs"]
    assert main([*argv, str(tmp_path / "pairs.csv"), "-o", str(model)]) == 2
    assert message in capsys.readouterr().err
    assert not model.exists()


def test_fit_without_pairs_still_needs_row_paired_tables(tmp_path, capsys):
    _logs(tmp_path, np.random.default_rng(0))
    data, names = read_table(tmp_path / "t.csv")
    write_table(tmp_path / "t.csv", data[:100], names)
    argv = ["fit", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "-o", str(tmp_path / "m")]
    assert main(argv) == 2
    assert "--pairs" in capsys.readouterr().err


def test_pair_without_the_correspondence_extra_is_one_clear_line(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dtaidistance", None)  # `import dtaidistance` fails
    _logs(tmp_path, np.random.default_rng(0))
    out = tmp_path / "p.csv"
    argv = ["pair", str(tmp_path / "s.csv"), str(tmp_path / "t.csv"), "--by", "time"]
    assert main([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == (
        "lpa pair: pair_by_time needs dtaidistance, of the optional extra 'correspondence': "
        "pip install 'local-procrustes[correspondence]'\n"
    )
    assert not out.exists()
