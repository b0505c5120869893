"""The command line as a new user meets it: argument messages, start-up, streaming transfer."""

import io
import os
import stat
import subprocess
import sys

import numpy as np
import pytest

from local_procrustes import load
from local_procrustes.cli import main
from local_procrustes.datasets import paired_samples
from local_procrustes.io import read_table, write_table
from local_procrustes.robots import planar_2link

NAMES = ["q1", "q2", "x", "y"]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cli16")
    source, target = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    Zs, Zt = paired_samples(source, target, 150, random_state=0)
    Qs, _ = paired_samples(source, target, 2000, random_state=1)
    write_table(folder / "s.csv", Zs, NAMES)
    write_table(folder / "t.csv", Zt, [f"t{n}" for n in NAMES])
    write_table(folder / "data.csv", Qs, NAMES)
    model = folder / "lpa.npz"
    argv = ["fit", str(folder / "s.csv"), str(folder / "t.csv"), "-o", str(model)]
    assert main([*argv, "--method", "lpa", "--latent-dim", "3", "--n-min", "7"]) == 0
    return {"folder": folder, "model": model, "data": folder / "data.csv", "Qs": Qs}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["fit", "a", "b", "-o", "m", "--n-min", "abc"],
            "--n-min: expected a positive integer, got 'abc'",
        ),
        (
            ["fit", "a", "b", "-o", "m", "--n-min", "0"],
            "--n-min: expected a positive integer, got '0'",
        ),
        (["fit", "a", "b", "-o", "m", "--c-min", "abc"], "--c-min: expected a number, got 'abc'"),
        (
            ["fit", "a", "b", "-o", "m", "--seed", "-1"],
            "--seed: expected a non-negative integer, got '-1'",
        ),
        (
            ["transfer", "m", "d", "-o", "o", "--min-support", "2"],
            "--min-support: expected a quantile in [0, 1], got '2'",
        ),
        (
            ["transfer", "m", "d", "-o", "o", "--min-log-likelihood", "x"],
            "--min-log-likelihood: expected a number, got 'x'",
        ),
        (  # NaN kept no row and exited 0
            ["transfer", "m", "d", "-o", "o", "--min-log-likelihood", "nan"],
            "--min-log-likelihood: expected a finite number, got 'nan'",
        ),
        (
            ["transfer", "m", "d", "-o", "o", "--min-log-likelihood", "inf"],
            "--min-log-likelihood: expected a finite number, got 'inf'",
        ),
        (
            ["reproduce", "twolink", "--jobs", "two"],
            "--jobs: expected a positive integer, got 'two'",
        ),
        (["demo", "--n-train", "1.5"], "--n-train: expected a positive integer, got '1.5'"),
    ],
)
def test_argument_errors_say_what_the_option_expects(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "_int" not in err and "_float" not in err and "invalid" not in err


HEAVY = (
    "numpy",
    "scipy",
    "sklearn",
    "numba",
    "matplotlib",
    "pyarrow",
    "local_procrustes.procrustes",
)


@pytest.mark.parametrize(
    "argv", [["--help"], ["fit", "--help"], ["reproduce", "--help"], ["transfer", "--help"]]
)
def test_help_imports_no_heavy_module(argv):
    code = (
        "import sys\nfrom local_procrustes.cli import main\n"
        f"try:\n    main({argv!r})\nexcept SystemExit:\n    pass\n"
        f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]"


def test_transfer_streams_in_chunks_with_the_same_rows(setup, tmp_path, monkeypatch):
    from local_procrustes import io as lpa_io

    monkeypatch.setattr(lpa_io, "BLOCK_BYTES", 4096)  # ~50 rows a chunk, 40 chunks
    est = load(setup["model"])
    out = tmp_path / "o.csv"
    argv = ["transfer", str(setup["model"]), str(setup["data"]), "-o", str(out)]
    assert main([*argv, "--support", "--min-support", "0.05"]) == 0
    data, names = read_table(out)
    keep = est.support(setup["Qs"]).log_likelihood >= est.support_threshold(0.05)
    assert names == ["tq1", "tq2", "tx", "ty", "support"]
    # Chunks of 50 rows against one batch of 2000: the same arithmetic, but BLAS blocks the
    # products by batch size, so rows agree to round-off (about 1e-11 here), not bit for bit.
    np.testing.assert_allclose(data[:, :4], est.predict(setup["Qs"])[keep], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        data[:, 4], est.support(setup["Qs"]).log_likelihood[keep], rtol=1e-9, atol=1e-9
    )


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_only_on_a_terminal(setup, tmp_path, monkeypatch, capsys):
    argv = ["transfer", str(setup["model"]), str(setup["data"]), "-o", str(tmp_path / "o.csv")]
    assert main(argv) == 0
    assert capsys.readouterr().err == ""
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(argv) == 0
    assert "lpa transfer:" in terminal.getvalue() and "B/s" in terminal.getvalue()


def test_transfer_output_honours_the_umask_and_is_atomic(setup, tmp_path):
    previous = os.umask(0o027)
    try:
        out = tmp_path / "o.csv"
        assert main(["transfer", str(setup["model"]), str(setup["data"]), "-o", str(out)]) == 0
        assert stat.S_IMODE(out.stat().st_mode) == 0o640
    finally:
        os.umask(previous)
    bad = tmp_path / "bad.csv"
    lines = setup["data"].read_text().splitlines()
    lines[1500] = "1,2,oops,4"
    bad.write_text("\n".join(lines) + "\n")
    before = out.read_bytes()
    assert main(["transfer", str(setup["model"]), str(bad), "-o", str(out)]) == 2
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "o.csv"]


def test_transfer_line_of_a_late_defect_and_output_directory(setup, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    lines = setup["data"].read_text().splitlines()
    lines[1500] = "1,2,oops,4"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o.csv"
    assert main(["transfer", str(setup["model"]), str(bad), "-o", str(out)]) == 2
    assert "line 1501, column 'x': 'oops' is not a number" in capsys.readouterr().err
    folder = tmp_path / "results"
    folder.mkdir()
    assert main(["transfer", str(setup["model"]), str(setup["data"]), "-o", str(folder)]) == 2
    err = capsys.readouterr().err
    assert f"{folder} is a directory" in err and ".tmp" not in err
    assert not out.exists() and list(folder.iterdir()) == []
