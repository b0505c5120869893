"""``lpa learn`` and ``lpa predict`` end to end on tiny tables."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from local_procrustes import Procrustes
from local_procrustes.cli import learn, predict
from local_procrustes.io import read_table, write_table
from local_procrustes.models.target import TargetModel


def _lpa(argv: list[str]) -> int:
    """Run ``lpa`` on `argv`: through the registered commands once learn/predict are listed."""
    from local_procrustes import cli

    if learn in getattr(cli, "COMMANDS", ()) and predict in cli.COMMANDS:
        return cli.main(argv)
    parser = argparse.ArgumentParser(prog="lpa")
    sub = parser.add_subparsers(dest="command", required=True)
    for command in (learn, predict):
        command.add_parser(sub).set_defaults(run=command.run)
    args = parser.parse_args(argv)
    return args.run(args)


def _rows(n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.5, 1.5, size=(n, 2))
    x_t = np.sin(2.0 * q[:, 0]) * np.cos(1.5 * q[:, 1]) + 0.3 * q[:, 1]
    return np.column_stack([q, (x_t - 0.1) / 2.0]), np.column_stack([q, x_t])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("learn")
    Zs, Zt = _rows(12, 0)
    log = _rows(300, 1)[0]
    write_table(d / "src.csv", Zs, ["a1", "a2", "xs"])
    write_table(d / "tgt.csv", Zt, ["q1", "q2", "x"])
    # The log has an extra time column and its columns in another order: read by name.
    write_table(
        d / "log.csv", np.column_stack([np.arange(300), log[:, ::-1]]), ["t", "xs", "a2", "a1"]
    )
    write_table(d / "q.csv", _rows(25, 2)[1][:, :2], ["q1", "q2"])
    return d


def _learn_args(files, out, *extra):
    return [
        "learn",
        str(files / "src.csv"),
        str(files / "tgt.csv"),
        "--source-data",
        str(files / "log.csv"),
        "--inputs",
        "q1,q2",
        "--outputs",
        "x",
        "-o",
        str(out),
        *extra,
    ]


def test_learn_prints_one_verdict_line_and_predict_writes_by_name(files, tmp_path, capsys):
    out = tmp_path / "model.npz"
    assert _lpa(_learn_args(files, out)) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    # PA maps this source exactly: 300 transferred rows beat 8 own rows a fold.
    assert lines[0].startswith("transfer pays: ") and "your 12 rows alone" in lines[0]
    assert lines[0].endswith(f"[q1, q2] -> [x] saved to {out}")
    model = TargetModel.load(out)
    assert model.output_names == ["x"]

    pred = tmp_path / "pred.csv"
    assert _lpa(["predict", str(out), str(files / "q.csv"), "-o", str(pred)]) == 0
    Y, names = read_table(pred)
    assert names == ["x"]
    q = read_table(files / "q.csv")[0]
    np.testing.assert_allclose(Y, model.predict(q), rtol=1e-12, atol=1e-15)


def test_learn_with_a_saved_mapping_and_never(files, tmp_path, capsys):
    Zs, Zt = _rows(12, 0)
    pa = Procrustes().fit(Zs, Zt)
    pa.source_columns_, pa.target_columns_ = ["a1", "a2", "xs"], ["q1", "q2", "x"]
    pa.save(tmp_path / "pa.npz")
    out = tmp_path / "own.npz"
    argv = _learn_args(files, out, "--mapping", str(tmp_path / "pa.npz"), "--transfer", "never")
    assert _lpa(argv) == 0
    line = capsys.readouterr().out.strip()
    assert "saved the model of your own rows (transfer='never')" in line


def test_predict_a_mapping_writes_its_target_columns(files, tmp_path):
    Zs, Zt = _rows(12, 0)
    pa = Procrustes().fit(Zs, Zt)
    pa.source_columns_, pa.target_columns_ = ["a1", "a2", "xs"], ["q1", "q2", "x"]
    pa.save(tmp_path / "pa.npz")
    out = tmp_path / "t.csv"
    assert _lpa(["predict", str(tmp_path / "pa.npz"), str(files / "src.csv"), "-o", str(out)]) == 0
    Y, names = read_table(out)
    assert names == ["q1", "q2", "x"]
    np.testing.assert_allclose(Y, pa.predict(Zs), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    "change, message",
    [
        (("--inputs", "q1,nope"), "no target column 'nope'"),
        (("--outputs", "q1"), "share a column"),
        (("--folds", "1"), "--folds must be at least 2"),
        (("--transfer", "sometimes"), None),  # argparse: exit 2 from the parser
    ],
)
def test_learn_bad_input_exits_2_and_writes_nothing(files, tmp_path, capsys, change, message):
    out = tmp_path / "m.npz"
    argv = _learn_args(files, out)
    flag = argv.index(change[0]) if change[0] in argv else None
    if flag is None:
        argv += list(change)
    else:
        argv[flag + 1] = change[1]
    if message is None:
        with pytest.raises(SystemExit) as exit_info:
            _lpa(argv)
        assert exit_info.value.code == 2
    else:
        assert _lpa(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("lpa learn: ") and message in err[0]
    assert not out.exists()


def test_unpaired_tables_and_missing_columns_exit_2(files, tmp_path, capsys):
    write_table(tmp_path / "short.csv", _rows(5, 0)[1], ["q1", "q2", "x"])
    argv = _learn_args(files, tmp_path / "m.npz")
    argv[2] = str(tmp_path / "short.csv")
    assert _lpa(argv) == 2
    assert "row-paired" in capsys.readouterr().err
    model = TargetModel(input_names=["q1", "q2"], output_names=["x"], random_state=0)
    model.fit(*np.split(_rows(20, 0)[1], [2], axis=1)).save(tmp_path / "m.npz")
    out = tmp_path / "p.csv"
    assert _lpa(["predict", str(tmp_path / "m.npz"), str(files / "src.csv"), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("lpa predict: ") and "no column 'q1'" in err
    assert not out.exists()
