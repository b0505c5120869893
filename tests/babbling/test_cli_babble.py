"""``lpa babble``: end to end on a built-in arm, with transfer, resumable."""

from __future__ import annotations

import numpy as np

from local_procrustes.babbling import LocalLinearInverse
from local_procrustes.cli import main


def test_babble_saves_an_inverse_model_within_limits(tmp_path, capsys):
    out = tmp_path / "inverse.npz"
    assert main(["babble", "--robot", "2link", "--samples", "200", "-o", str(out)]) == 0
    assert "200 samples" in capsys.readouterr().out
    model = LocalLinearInverse.load(out)
    assert model.source_columns_ == ["x", "y"]
    q = model.predict(np.random.default_rng(0).uniform(-2, 2, (50, 2)))
    lim = model.joint_limits_
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])


def test_babble_with_transfer_and_resume(tmp_path, capsys):
    out, state = tmp_path / "inverse.npz", tmp_path / "run.npz"
    common = ["--robot", "2link", "-o", str(out), "--state", str(state)]
    args = ["babble", *common, "--source", "2link-source", "--transfer-after", "100"]
    assert main([*args, "--mapping", "pa", "--samples", "200"]) == 0
    assert "transferred" in capsys.readouterr().out
    assert main(["babble", *common, "--samples", "300"]) == 0
    assert "300 samples" in capsys.readouterr().out


def test_babble_bad_input_fails_cleanly(tmp_path, capsys):
    out = str(tmp_path / "x.npz")
    assert main(["babble", "--robot", "nope", "--samples", "10", "-o", out]) == 2
    assert "lpa babble:" in capsys.readouterr().err
    assert (
        main(
            ["babble", "--robot", "2link", "--source", "2link-source", "--samples", "10", "-o", out]
        )
        == 2
    )
    assert "go together" in capsys.readouterr().err
