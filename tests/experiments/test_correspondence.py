"""The correspondence experiment at its tiny scale: rows, claims, figures, and purity."""

import math

import numpy as np
import pytest

from local_procrustes import experiments
from local_procrustes.report import rows_to_csv

# pair_seconds is the one column a seed does not decide (wall clock).
_CLOCK = "pair_seconds"


@pytest.fixture(scope="module")
def tiny():
    module = experiments.get("correspondence")
    return module, module.run(module.SCALES["tiny"], 3)


def test_tiny_run_rows_claims_and_figures(tiny, tmp_path):
    module, rows = tiny
    config = module.SCALES["tiny"]
    kinds = {(r["pairing"], r["kind"], r["mapping"]) for r in rows}
    for pairing in config.pairings:
        for mapping in config.mappings:
            assert (pairing, "found", mapping) in kinds and (pairing, "true", mapping) in kinds
    assert ("unpaired", "oracle", "pa") in kinds and ("time", "oracle", "gp") in kinds
    for row in rows:
        assert 0 <= row["share_correct"] <= 1 and 0 < row["fraction_source"] <= 1
        assert row["arms"] == "paper"
    # Noise-free logs of one task: DTW pairs lie on the true path (share 1), and planted
    # task-space partners are found exactly.
    for pairing in ("time", "task"):
        found = [r for r in rows if r["pairing"] == pairing and r["kind"] == "found"]
        assert min(r["share_correct"] for r in found) == 1.0
    paths = module.figures(rows, None, tmp_path)
    assert {p.stem for p in paths} == {"correspondence_ratios", "correspondence_share_correct"}


def _rmse(rows, method, column="mapping_rmse"):
    (row,) = [r for r in rows if r["method"] == method]
    return row[column]


def test_tiny_run_mapping_errors(tiny):
    _, rows = tiny
    for pairing in ("time", "unpaired"):
        for mapping in ("pa", "lpa", "gp"):
            # True pairs of `time` and `unpaired` put both arms at the same joint angles
            # (noise 0 at tiny scale): every mapping copies those columns, so the joints
            # add exactly nothing to the error and the two RMSEs are the same number.
            method = f"{pairing}/true/{mapping}"
            assert _rmse(rows, method) == _rmse(rows, method, "mapping_rmse_x")
        # A smooth map on exact pairs: the GP is orders of magnitude below PA's linear
        # fit (tests/test_mappings.py measures ~1e-5 m against ~3e-2 m on 200 pairs of
        # 2-link arms); 100x leaves a wide margin.
        assert _rmse(rows, f"{pairing}/true/gp") < _rmse(rows, f"{pairing}/true/pa") / 100
    for mapping in ("pa", "lpa", "gp"):
        # Task-space pairs share the end-effector position to the IK tolerance of
        # workspace_pairs (1e-10 m), and so do the held-out pairs: a map that carries the
        # positions onto themselves errs by a few 1e-10 m there; 1e-9 m bounds it.
        for kind in ("found", "true"):
            assert _rmse(rows, f"task/{kind}/{mapping}", "mapping_rmse_x") < 1e-9
    # Noise-free task-space logs: every planted pair is found and nothing else (share 1,
    # all 150 rows), so the found pairs are the true pairs in another order and PA, a
    # closed-form least-squares fit, gives the same map up to the order of summation.
    found, true = _rmse(rows, "task/found/pa"), _rmse(rows, "task/true/pa")
    assert math.isclose(found, true, rel_tol=1e-9)


def test_claims_on_the_tiny_rows(tiny):
    module, rows = tiny
    # tiny runs only N = 150: claims at N = 1000 are absent rather than wrong.
    assert module.claims(rows) == []
    # The same rows labelled N = 1000 are decided: by task, found and true pairs coincide
    # (above), so the ratio is 1.00x and the claim holds; the others are decided either way.
    at_1000 = [{**r, "n_train": 1000} for r in rows]
    by_pairing = {c.claim.split(":")[0]: c for c in module.claims(at_1000)}
    assert set(by_pairing) == {"by time", "by task", "unpaired"}
    assert by_pairing["by task"].holds is True and "1.00x" in by_pairing["by task"].measured
    for pairing, claim in by_pairing.items():
        assert isinstance(claim.holds, bool), pairing
    time_ratio = module.ratio(at_1000, "twolink", "time", 1000, 0.0)
    assert f"{time_ratio:.2f}x" in by_pairing["by time"].measured
    assert by_pairing["by time"].holds is (time_ratio <= 1.2)


def test_run_is_pure(tiny):
    module, rows = tiny
    again = module.run(module.SCALES["tiny"], 3)
    strip = [[{k: v for k, v in r.items() if k != _CLOCK} for r in rs] for rs in (rows, again)]
    assert rows_to_csv(strip[0]) == rows_to_csv(strip[1])


def test_ratio_against_true_pairs():
    module = experiments.get("correspondence")
    base = {"setup": "s", "pairing": "time", "n_train": "1000", "noise": "0.0"}
    rows = [
        {**base, "kind": "found", "mapping": "pa", "mapping_rmse": "2.0"},
        {**base, "kind": "true", "mapping": "pa", "mapping_rmse": "1.0"},
        {**base, "kind": "found", "mapping": "lpa", "mapping_rmse": "0.3"},
        {**base, "kind": "true", "mapping": "lpa", "mapping_rmse": "0.2"},
    ]
    # The better mapping on each side: 0.3 / 0.2.
    assert math.isclose(module.ratio(rows, "s", "time", 1000, 0.0), 1.5)
    assert math.isclose(module.ratio(rows, "s", "time", 1000, 0.0, mapping="pa"), 2.0)
    claim = module.claims(rows)[0]
    assert claim.holds is False and "1.50x" in claim.measured
    assert np.isnan(module.ratio(rows, "s", "task", 1000, 0.0))


def test_missing_descriptions_are_recorded_and_warned(monkeypatch):
    # Without the UR descriptions the run falls back to the vendor DH tables: it must say
    # so (a warning naming what replaced what) and every row must record which arms it
    # measured, or DH numbers pass for URDF ones.
    import local_procrustes.robots as robots

    module = experiments.get("correspondence")

    def missing(name, *args, **kwargs):
        raise OSError(f"no description of {name!r} here")

    monkeypatch.setattr(robots, "load_description", missing)
    with pytest.warns(RuntimeWarning, match=r"no description of 'ur5'.*vendor DH tables"):
        arms = module._arms("ur5_ur10")
    assert arms.kind == "dh" and arms.source.n_joints == arms.target.n_joints == 6
    config = module.Config(
        n_runs=1,
        setups=("ur5_ur10",),
        pairings=("task",),
        sizes=(30,),
        noises=(0.0,),
        mappings=("pa",),
        n_eval=30,
    )
    with pytest.warns(RuntimeWarning, match="DH tables"):
        rows = module.run(config, 0)
    assert rows and {r["arms"] for r in rows} == {"dh"}
