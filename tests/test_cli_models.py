import numpy as np
import pytest

from local_procrustes import load
from local_procrustes.cli import main
from local_procrustes.datasets import paired_samples
from local_procrustes.io import read_table, write_table
from local_procrustes.robots import planar_2link

SOURCE_NAMES = ["q1", "q2", "x", "y"]
TARGET_NAMES = ["tq1", "tq2", "tx", "ty"]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli")
    Zs, Zt = paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 150, random_state=0)
    Qs, _ = paired_samples(planar_2link(0.3, 0.25), planar_2link(0.6, 0.2), 300, random_state=1)
    paths = {
        "source": folder / "source.csv",
        "target": folder / "target.csv",
        "both": folder / "both.csv",
        "data": folder / "data.csv",
        "data_npy": folder / "data.npy",
        "folder": folder,
    }
    write_table(paths["source"], Zs, SOURCE_NAMES)
    write_table(paths["target"], Zt, TARGET_NAMES)
    write_table(paths["both"], np.hstack([Zs, Zt]), SOURCE_NAMES + TARGET_NAMES)
    # Extra column first and shuffled order: selection by name must cope.
    write_table(
        paths["data"], np.column_stack([np.arange(300), Qs[:, ::-1]]), ["id", *SOURCE_NAMES[::-1]]
    )
    np.save(paths["data_npy"], Qs)
    paths["Qs"] = Qs
    return paths


@pytest.fixture(scope="module")
def lpa_model(files):
    path = files["folder"] / "lpa.npz"
    code = main(
        [
            "fit",
            str(files["source"]),
            str(files["target"]),
            "-o",
            str(path),
            "--method",
            "lpa",
            "--latent-dim",
            "3",
            "--n-min",
            "7",
        ]
    )
    assert code == 0
    return path


def test_fit_saves_model_with_column_names(files, lpa_model, capsys):
    est = load(lpa_model)
    assert est.source_columns_ == SOURCE_NAMES and est.target_columns_ == TARGET_NAMES
    assert est.latent_dim == 3 and est.n_min == 7


def test_transfer_round_trip_in_target_column_order(files, lpa_model, tmp_path):
    out = tmp_path / "out.csv"
    assert main(["transfer", str(lpa_model), str(files["data"]), "-o", str(out)]) == 0
    data, names = read_table(out)
    assert names == TARGET_NAMES
    np.testing.assert_array_equal(data, load(lpa_model).predict(files["Qs"]))
    # .npy data has no names: the width must match and the result is the same.
    out2 = tmp_path / "out2.csv"
    assert main(["transfer", str(lpa_model), str(files["data_npy"]), "-o", str(out2)]) == 0
    np.testing.assert_array_equal(read_table(out2)[0], data)


def test_transfer_with_support_and_gate(files, lpa_model, tmp_path, capsys):
    est = load(lpa_model)
    out = tmp_path / "s.csv"
    assert main(["transfer", str(lpa_model), str(files["data"]), "-o", str(out), "--support"]) == 0
    data, names = read_table(out)
    assert names == [*TARGET_NAMES, "support"]
    np.testing.assert_allclose(data[:, -1], est.support(files["Qs"]).log_likelihood)
    gated = tmp_path / "g.csv"
    args = ["transfer", str(lpa_model), str(files["data"]), "-o", str(gated)]
    assert main([*args, "--min-support", "0.25"]) == 0
    message = capsys.readouterr().out
    keep = est.support(files["Qs"]).log_likelihood >= est.support_threshold(0.25)
    assert f"transferred {keep.sum()} of 300 rows" in message and "kept" in message
    np.testing.assert_array_equal(read_table(gated)[0], est.predict(files["Qs"][keep]))


def test_suggest_and_inspect(files, lpa_model, tmp_path, capsys):
    assert main(["suggest", str(lpa_model), str(files["data"]), "-n", "5"]) == 0
    printed = [int(line) for line in capsys.readouterr().out.split()]
    np.testing.assert_array_equal(printed, load(lpa_model).suggest(5, files["Qs"]))
    out = tmp_path / "sug.csv"
    assert main(["suggest", str(lpa_model), str(files["data"]), "-n", "5", "-o", str(out)]) == 0
    rows, names = read_table(out)
    assert names == ["index", *SOURCE_NAMES]
    np.testing.assert_array_equal(rows[:, 0], printed)
    assert main(["inspect", str(lpa_model)]) == 0
    text = capsys.readouterr().out
    assert "LocalProcrustes" in text and "clusters:" in text and "q1, q2, x, y" in text
    assert "support of the training pairs" in text


def test_fit_pa_from_one_file_by_index_and_name(files, tmp_path, capsys):
    model = tmp_path / "pa.npz"
    args = ["fit", str(files["both"]), str(files["both"]), "-o", str(model), "--method", "pa"]
    assert main([*args, "--source-columns", "0,1,x,y", "--target-columns", "tq1,tq2,6,-1"]) == 0
    est = load(model)
    assert est.source_columns_ == SOURCE_NAMES and est.target_columns_ == TARGET_NAMES
    out = tmp_path / "o.csv"
    assert main(["transfer", str(model), str(files["data"]), "-o", str(out)]) == 0
    assert read_table(out)[1] == TARGET_NAMES
    assert main(["transfer", str(model), str(files["data"]), "-o", str(out), "--support"]) == 2
    assert "no support" in capsys.readouterr().err
    assert main(["inspect", str(model)]) == 0


def test_fit_sides_of_different_widths_through_a_shared_space(files, tmp_path):
    model = tmp_path / "shared.npz"
    args = ["fit", str(files["source"]), str(files["target"]), "-o", str(model)]
    args += ["--target-columns", "tq1,tq2,tx", "--shared-dim", "3", "--n-min", "7"]
    args += ["--method", "lpa"]
    assert main(args) == 0
    out = tmp_path / "o.csv"
    assert main(["transfer", str(model), str(files["data"]), "-o", str(out), "--support"]) == 0
    assert read_table(out)[1] == ["tq1", "tq2", "tx", "support"]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fit", "{missing}", "{target}", "-o", "{out}"], "no data file"),
        (
            ["fit", "{source}", "{target}", "-o", "{out}", "--source-columns", "q9"],
            "has no column 'q9'",
        ),
        (["fit", "{source}", "{data}", "-o", "{out}"], "must be row-paired"),
        (
            ["fit", "{source}", "{target}", "-o", "{out}", "--method", "lpa", "--n-min", "2"],
            "n_min must be at least",
        ),
        (["fit", "{source}", "{target}", "-o", "{out}", "--shared-dim", "2"], "needs --method"),
        (  # --method gp has no shared space: the flag was dropped without a word
            ["fit", "{source}", "{target}", "-o", "{out}", "--method", "gp", "--shared-dim", "2"],
            "--shared-dim needs --method pa or lpa; --method gp has no shared space",
        ),
        (
            ["transfer", "{model}", "{data}", "-o", "{out}", "--columns", "id,q1"],
            "choose them with --columns",
        ),
        (["transfer", "{source}", "{data}", "-o", "{out}"], "not a local-procrustes model file"),
        (["transfer", "{missing}", "{data}", "-o", "{out}"], "no model file"),
        (["suggest", "{model}", "{data}", "-n", "301"], "exceeds the number of candidates"),
        (["inspect", "{data}"], "not a local-procrustes model file"),
    ],
)
def test_clear_errors_and_nothing_written(files, lpa_model, tmp_path, capsys, argv, message):
    out = tmp_path / "never.csv"
    names = {k: str(v) for k, v in files.items() if k != "Qs"}
    names.update(model=str(lpa_model), out=str(out), missing=str(tmp_path / "missing.csv"))
    assert main([a.format(**names) for a in argv]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_fit_auto_by_default_and_inspect_lists_the_candidates(files, tmp_path, capsys):
    model = tmp_path / "auto.npz"
    assert main(["fit", str(files["source"]), str(files["target"]), "-o", str(model)]) == 0
    assert "picked" in capsys.readouterr().out
    est = load(model)
    assert type(est).__name__ == "AutoMapping"
    assert main(["inspect", str(model)]) == 0
    text = capsys.readouterr().out
    assert f"picked: {est.best_}" in text
    for name, rmse in est.validation_rmse_.items():
        assert f"{name:<12} validation RMSE {rmse:.6g}" in text
    out = tmp_path / "o.csv"
    assert main(["transfer", str(model), str(files["data"]), "-o", str(out)]) == 0
    rows, names = read_table(out)
    assert names == TARGET_NAMES
    np.testing.assert_allclose(rows, est.predict(files["Qs"]), rtol=0, atol=1e-12)


def test_lpa_options_with_another_method_are_named_as_ignored(files, tmp_path, capsys):
    model = tmp_path / "pa.npz"
    args = ["fit", str(files["source"]), str(files["target"]), "-o", str(model), "--method"]
    assert main([*args, "pa", "--n-min", "7", "--c-min", "0.01"]) == 0
    err = capsys.readouterr().err
    assert err == (
        "lpa fit: warning: --c-min, --n-min: for --method lpa only; --method pa ignores them\n"
    )
    assert main([*args, "pa"]) == 0
    assert capsys.readouterr().err == ""
    assert main([*args, "lpa", "--n-min", "7", "--c-min", "0.01", "--latent-dim", "3"]) == 0
    assert capsys.readouterr().err == ""
    est = load(model)
    assert (est.n_min, est.c_min, est.latent_dim, est.n_init) == (7, 0.01, 3, 3)


def test_inspect_prints_the_models_description(files, lpa_model, tmp_path, capsys):
    est = load(lpa_model)
    assert main(["inspect", str(lpa_model)]) == 0
    text = capsys.readouterr().out
    for key, value in est.describe().items():
        if key != "model":
            assert f"  {key}: {value}" in text
    lwpr = tmp_path / "lwpr.npz"
    from local_procrustes.models import LWPR

    rng = np.random.default_rng(0)
    X = rng.uniform(size=(50, 2))
    LWPR().fit(X, np.sin(X)).save(lwpr)
    assert main(["inspect", str(lwpr)]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"{lwpr}: LWPR\n  inputs: 2, outputs: 2; receptive fields")
    assert main(["transfer", str(lwpr), str(files["data"]), "-o", str(tmp_path / "o.csv")]) == 2
    assert "holds a LWPR, not a mapping" in capsys.readouterr().err
