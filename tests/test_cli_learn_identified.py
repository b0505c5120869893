"""``lpa learn --learner identified`` end to end: a JointState log -> identified model -> torques.

A UR5 with the unmodelled effects of ``typical_effects`` (2 kg payload, friction, armature,
torque noise) follows a Fourier excitation trajectory at 200 Hz; its log (MCAP, written by
``logs.write_joint_states``) holds the positions, the velocities and the measured efforts.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("rosbags")

from local_procrustes.cli import main
from local_procrustes.excitation import fourier_excitation
from local_procrustes.io import read_table, write_table
from local_procrustes.logs import write_joint_states
from local_procrustes.logs.derivatives import (
    DEFAULT_WINDOW,
    dynamics_names,
    noise_gain,
)
from local_procrustes.models.identified import IdentifiedDynamics
from local_procrustes.models.target import TargetModel
from local_procrustes.robots.dynamics import ArmDynamics, typical_effects

RATE = 200.0
DURATION = 10.0


def _trajectory(arm, seed):
    return fourier_excitation(arm, duration=DURATION, rate=RATE, random_state=seed)


def _write_log(path, name, seed, *, velocities=True):
    arm = ArmDynamics(name, typical_effects(name, random_state=seed))
    traj = _trajectory(arm, seed)
    tau = arm.inverse_dynamics(traj.q, traj.qd, traj.qdd, noise=True, random_state=seed)
    joints = IdentifiedDynamics(arm=name).joint_names()
    write_joint_states(
        path,
        100.0 + traj.t,
        joints,
        traj.q,
        traj.qd if velocities else None,
        tau,
    )
    return arm, traj, joints


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    d = tmp_path_factory.mktemp("identified")
    arm, traj, joints = _write_log(d / "ur5_log", "ur5", 0, velocities=False)
    # Held out: another excitation of the same arm, exact states, noise-free torques.
    test = _trajectory(arm, 1)
    write_table(d / "test.csv", np.hstack([test.q, test.qd, test.qdd]), dynamics_names(joints)[:18])
    truth = arm.inverse_dynamics(test.q, test.qd, test.qdd)
    return d, arm, traj, joints, truth


def test_log_to_identified_model_to_torques_by_name(ur5, capsys):
    d, arm, traj, joints, truth = ur5
    out = d / "model.npz"
    code = main(
        ["learn", str(d / "ur5_log"), "--learner", "identified", "--description", "ur5",
         "--rate", "200", "-o", str(out)]
    )  # fmt: skip
    assert code == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("identified ur5 from your 2000 rows alone (no source")
    assert "ur5's description alone" in line and line.endswith(f"saved to {out}")
    e_fit, e_nominal = (float(v) for v in _numbers(line))
    assert e_fit < 0.1 * e_nominal  # the payload and friction the description misses

    pred = d / "pred.csv"
    assert main(["predict", str(out), str(d / "test.csv"), "-o", str(pred)]) == 0
    values, names = read_table(pred)
    assert names == [f"tau_{j}" for j in joints]
    model = TargetModel.load(out)
    assert model.estimator_.projected_ in (False, True)  # fitted, consistent (checked at fit)

    # Tolerance per joint. Noise: least squares with p parameters shared by the n_j N
    # equations of N rows (n_j joints) of white torque noise sigma_j predicts with an RMS
    # error of about sigma_j sqrt(p / (n_j N)) on states like the training ones (the hat
    # matrix's trace p spread over the equations): 60 + 18 = 78 parameters, 6 x 2000
    # equations: 0.08 sigma_j. Differentiator: the accelerations' error, the filter's
    # noise-free bias on this trajectory (its harmonics, <= 0.5 Hz, pass with gain error
    # < 1e-4: ~3e-4 rad/s^2), times the arm's inertia; measured below on the training log
    # through the true model. Bound: 3x the noise term plus twice the differentiator's.
    sigma = np.asarray(arm.effects.noise_std)
    p, n = 78, len(traj.t) * len(joints)
    qdd_sg = _log_accelerations(d / "ur5_log", joints)
    deriv_err = np.sqrt(
        np.mean((arm.inverse_dynamics(traj.q, traj.qd, qdd_sg) - arm.inverse_dynamics(
            traj.q, traj.qd, traj.qdd)) ** 2, axis=0)
    )  # fmt: skip
    bound = 3 * sigma * np.sqrt(p / n) + 2 * deriv_err
    rms = np.sqrt(np.mean((values - truth) ** 2, axis=0))
    assert np.all(rms < bound), (rms, bound)
    # ... and the bound is far below what the description alone gets wrong.
    nominal = np.sqrt(np.mean((arm.rigid_body(*_split(d / "test.csv")) - truth) ** 2, axis=0))
    assert np.all(bound < 0.2 * nominal)


def _numbers(line):
    import re

    fit = re.search(r"rows alone \(no source to transfer from\): ([0-9.e+-]+) 3-fold", line)
    nominal = re.search(r"description alone: ([0-9.e+-]+)", line)
    return fit.group(1), nominal.group(1)


def _split(path):
    X = read_table(path)[0]
    return X[:, :6], X[:, 6:12], X[:, 12:]


def _log_accelerations(path, joints):
    from local_procrustes.logs import read_log
    from local_procrustes.logs.derivatives import dynamics_table

    table = dynamics_table(read_log(path, joints=joints, rate=RATE))
    return table.X()[:, 12:]


def test_the_differentiators_noise_free_error_is_small_here(ur5):
    """The tolerance's differentiator term is a real error, not a second noise term."""
    _, _, traj, joints, _ = ur5
    qdd = _log_accelerations(ur5[0] / "ur5_log", joints)
    err = np.abs(qdd - traj.qdd).max()
    assert 0 < err < 1e-2 * np.abs(traj.qdd).max()
    assert noise_gain(DEFAULT_WINDOW, 1 / RATE) > 100  # why positions are not noised here


def test_source_prior_and_refusals(ur5, tmp_path, capsys):
    d = ur5[0]
    _write_log(tmp_path / "ur3_log", "ur3", 2)
    out = tmp_path / "m.npz"
    code = main(
        ["learn", str(tmp_path / "ur3_log"), str(d / "ur5_log"), "--learner", "identified",
         "--description", "ur5", "--source-description", "ur3", "--rate", "200",
         "-o", str(out)]
    )  # fmt: skip
    assert code == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    # Either verdict is right here (the UR3's prior against the UR5's own description):
    # the line gives both errors and says which model it saved.
    assert "3-fold RMSE" in line and "with transfer vs" in line and " alone" in line
    assert ("saved the model with transfer" in line) != ("saved the model of your own" in line)
    assert TargetModel.load(out).predict(np.zeros((2, 18))).shape == (2, 6)

    # Refusals: no description, a log without efforts, gp without its pairs.
    assert main(["learn", str(d / "ur5_log"), "--learner", "identified", "-o", str(out)]) == 2
    assert "needs --description" in capsys.readouterr().err
    t = 100.0 + np.arange(100) / RATE
    write_joint_states(tmp_path / "no_effort", t, ur5[3], np.zeros((100, 6)))
    assert (
        main(["learn", str(tmp_path / "no_effort"), "--learner", "identified",
              "--description", "ur5", "-o", str(out)])
        == 2
    )  # fmt: skip
    assert "no efforts" in capsys.readouterr().err
    assert main(["learn", str(d / "ur5_log"), "-o", str(out)]) == 2
    assert "needs SOURCE_PAIRS" in capsys.readouterr().err


def test_a_plain_dynamics_table_learns_too(ur5, tmp_path, capsys):
    """A CSV of q_<joint>, qd_<joint>, qdd_<joint>, tau_<joint> (e.g. the rows of another
    tool) is read by name, in the description's joint order whatever the file's order."""
    _, arm, traj, joints, _ = ur5
    tau = arm.inverse_dynamics(traj.q, traj.qd, traj.qdd)
    values = np.hstack([traj.q, traj.qd, traj.qdd, tau])[:400]
    names = dynamics_names(joints)
    write_table(tmp_path / "rows.csv", values[:, ::-1], names[::-1])
    out = tmp_path / "m.npz"
    args = ["learn", str(tmp_path / "rows.csv"), "--learner", "identified", "--description",
            "ur5", "-o", str(out)]  # fmt: skip
    assert main(args) == 0
    assert "from your 400 rows alone" in capsys.readouterr().out
    # Noise-free rows of a model the regressor holds: the training torques to ~1e-6.
    pred = TargetModel.load(out).predict(values[:, :18])
    assert np.abs(pred - tau[:400]).max() < 1e-6 * np.abs(tau).max()
    write_table(tmp_path / "bad.csv", values[:, :18], names[:18])
    assert main([*args[:1], str(tmp_path / "bad.csv"), *args[2:]]) == 2
    assert "without the column 'tau_shoulder_pan_joint'" in capsys.readouterr().err
