"""Every experiment's claims, decided on constructed rows: rows where each must hold, rows
where each must not.

The rows are built as the experiments write them (``results.csv`` read back: cells may be
strings), with only the columns each ``claims(rows)`` reads. The numbers sit far from the
thresholds of the claims (a factor of two or more), so a verdict changes only when the
claim's logic does.
"""

from __future__ import annotations

import math

import pytest

from local_procrustes.experiments import (
    baselines,
    correspondence,
    hetero,
    linksweep,
    realarms,
    threedof,
    trajectory,
    twolink,
)


def _verdicts(claims) -> list:
    return [c.holds for c in claims]


def _curve(method: str, ns, **columns) -> list[dict]:
    """Rows of one method at each size: ``columns`` maps a column to its values by size."""
    return [
        {"method": method, "n_train": str(n), **{k: str(v[i]) for k, v in columns.items()}}
        for i, n in enumerate(ns)
    ]


# -- twolink (Sec. IV-A, experiment 1) -----------------------------------------------------------

_NS = (50, 200, 1000, 2000)


def _twolink_rows(*, gt, lpa_model, nt_model, pa_map, lpa_map, pa_model) -> list[dict]:
    return [
        {"method": "ground_truth", "n_train": "10000", "model_rmse": str(gt)},
        {"method": "ground_truth_tuned", "n_train": "10000", "model_rmse": str(0.9 * gt)},
        *_curve("lpa", _NS, model_rmse=lpa_model, mapping_rmse=lpa_map),
        *_curve("pa", _NS, model_rmse=pa_model, mapping_rmse=pa_map),
        *_curve("no_transfer", _NS, model_rmse=nt_model),
    ]


def test_twolink_claims_hold_on_rows_like_the_paper():
    rows = _twolink_rows(
        gt=0.0061,  # the paper's figure
        lpa_model=(0.02, 0.0065, 0.0062, 0.0061),  # within 10 % of it from N = 200
        nt_model=(0.05, 0.03, 0.01, 0.0066),  # only at N = 2000
        pa_map=(0.03, 0.02, 0.02, 0.02),  # flat from N = 200: converges first
        lpa_map=(0.02, 0.005, 0.002, 0.001),  # below PA at every size
        pa_model=(0.03, 0.02, 0.02, 0.02),  # > 2x LPA's at the largest N
    )
    claims = twolink.claims(rows)
    assert len(claims) == 6 and _verdicts(claims) == [True] * 6


def test_twolink_claims_fail_on_rows_against_the_paper():
    rows = _twolink_rows(
        gt=0.01,  # 64 % off the paper's 0.0061 (the claim allows 25 %)
        lpa_model=(0.05, 0.03, 0.02, 0.015),  # never within 10 % of the truth
        nt_model=(0.0105, 0.0105, 0.0105, 0.0105),  # within 10 % from N = 50
        pa_map=(0.05, 0.04, 0.03, 0.01),  # below LPA's at N = 2000, settles last
        lpa_map=(0.02, 0.02, 0.02, 0.02),  # settled from N = 50
        pa_model=(0.02, 0.02, 0.02, 0.02),  # not 2x LPA's 0.015
    )
    claims = twolink.claims(rows)
    assert len(claims) == 6 and _verdicts(claims) == [False] * 6


def test_twolink_claims_undecided_without_a_ground_truth():
    rows = [
        r
        for r in _twolink_rows(
            gt=0.0061,
            lpa_model=(0.02, 0.0065, 0.0062, 0.0061),
            nt_model=(0.05, 0.03, 0.01, 0.0066),
            pa_map=(0.03, 0.02, 0.02, 0.02),
            lpa_map=(0.02, 0.005, 0.002, 0.001),
            pa_model=(0.03, 0.02, 0.02, 0.02),
        )
        if not r["method"].startswith("ground_truth")
    ]
    assert _verdicts(twolink.claims(rows))[:3] == [None] * 3


# -- linksweep (Sec. IV-A, experiment 2) ---------------------------------------------------------


def _sweep_rows(*, on_map, on_model, pa_slope, lpa_map, lpa_model, nt_model=0.02) -> list[dict]:
    """One arm on the equal-ratio line (log_ratio 0) and five off it (0.1 ... 0.5)."""
    rows = []
    for k in range(6):
        log_ratio = 0.1 * k
        arm = {"log_ratio": str(log_ratio), "target_l1": str(0.3 + 0.1 * k), "target_l2": "0.2"}
        if k == 0:
            maps = {"pa": on_map, "lpa": on_map}
            models = {"pa": on_model, "lpa": on_model, "no_transfer": nt_model}
        else:
            maps = {"pa": 0.02 + pa_slope * log_ratio, "lpa": lpa_map}
            models = {"pa": 0.02, "lpa": lpa_model, "no_transfer": nt_model}
        for method, model in models.items():
            row = {**arm, "method": method, "model_rmse": str(model)}
            if method in maps:
                row["mapping_rmse_x"] = str(maps[method])
            rows.append(row)
    return rows


def test_linksweep_claims_hold_on_rows_like_the_paper():
    rows = _sweep_rows(
        on_map=1e-9,  # vanishes on the line (the claim: < 1e-6 m)
        on_model=0.001,  # < half the 0.02 off it
        pa_slope=0.1,  # PA's error grows with the ratio difference: Spearman 1
        lpa_map=0.001,  # < half PA's median
        lpa_model=0.005,  # below no transfer (0.02) and 1 cm on every arm
    )
    claims = linksweep.claims(rows)
    assert len(claims) == 4 and _verdicts(claims) == [True] * 4


def test_linksweep_claims_fail_on_rows_against_the_paper():
    rows = _sweep_rows(
        on_map=1e-3,  # does not vanish
        on_model=0.02,  # as large as off the line
        pa_slope=-0.02,  # PA's error shrinks as the ratios part: Spearman -1
        lpa_map=0.05,  # above PA's
        lpa_model=0.03,  # worse than no transfer, above 1 cm
    )
    claims = linksweep.claims(rows)
    assert len(claims) == 4 and _verdicts(claims) == [False] * 4


def test_linksweep_claims_undecided_without_an_arm_on_the_line():
    rows = [
        r
        for r in _sweep_rows(
            on_map=1e-9, on_model=0.001, pa_slope=0.1, lpa_map=0.001, lpa_model=0.005
        )
        if float(r["log_ratio"]) > 0
    ]
    assert _verdicts(linksweep.claims(rows))[0] is None


# -- threedof (Sec. IV-B) ------------------------------------------------------------------------


def _threedof_rows(
    *, lpa_err, pa_err, lpa_sr, pa_sr, lpa_model, pa_model, nt_model, ns=(100, 1000)
):
    return [
        *_curve(
            "lpa",
            ns,
            mapping_mean_error_x=lpa_err,
            mapping_success_rate=lpa_sr,
            model_rmse=lpa_model,
        ),
        *_curve(
            "pa", ns, mapping_mean_error_x=pa_err, mapping_success_rate=pa_sr, model_rmse=pa_model
        ),
        *_curve("no_transfer", ns, model_rmse=nt_model),
    ]


def test_threedof_claims_hold_on_rows_like_the_paper():
    rows = _threedof_rows(
        lpa_err=(0.01, 0.002),  # 5x lower with more data (the claim: 2x)
        pa_err=(0.02, 0.019),  # flat, and 9.5x LPA's at the largest N
        lpa_sr=(0.6, 0.9),
        pa_sr=(0.3, 0.3),  # most of PA's points off by more than 1 cm
        lpa_model=(0.01, 0.005),  # below no transfer at both sizes
        pa_model=(0.03, 0.02),  # above it at both
        nt_model=(0.02, 0.01),
    )
    claims = threedof.claims(rows)
    assert len(claims) == 5 and _verdicts(claims) == [True] * 5


def test_threedof_claims_fail_on_rows_against_the_paper():
    rows = _threedof_rows(
        lpa_err=(0.01, 0.008),  # barely lower
        pa_err=(0.02, 0.005),  # PA improves 4x
        lpa_sr=(0.5, 0.6),
        pa_sr=(0.9, 0.9),  # PA's points mostly accurate
        lpa_model=(0.03, 0.03),  # worse than no transfer
        pa_model=(0.01, 0.005),  # better than no transfer
        nt_model=(0.02, 0.01),
    )
    claims = threedof.claims(rows)
    assert len(claims) == 5 and _verdicts(claims) == [False] * 5


def test_threedof_claims_undecided_at_one_size():
    rows = _threedof_rows(
        lpa_err=(0.01,),
        pa_err=(0.02,),
        lpa_sr=(0.6,),
        pa_sr=(0.3,),
        lpa_model=(0.01,),
        pa_model=(0.03,),
        nt_model=(0.02,),
        ns=(100,),
    )
    assert _verdicts(threedof.claims(rows)) == [None]


# -- trajectory (Sec. IV-C) ----------------------------------------------------------------------


def _trajectory_rows(lpa: dict, pa: dict) -> list[dict]:
    keys = ("trajectory_rmse", "trajectory_max_error", "test_rmse", "test_median_error")
    return [
        {"method": m, "path_low_support": "0.1", **{k: str(v[i]) for i, k in enumerate(keys)}}
        for m, v in (("lpa", lpa), ("pa", pa))
    ]


def test_trajectory_claims_hold_on_rows_like_the_paper():
    # LPA's path within 1 cm, PA's 4x LPA's (the claim: 2x), LPA better off the path.
    rows = _trajectory_rows(lpa=(0.005, 0.01, 0.003, 0.002), pa=(0.02, 0.05, 0.01, 0.008))
    assert _verdicts(trajectory.claims(rows)) == [True] * 3


def test_trajectory_claims_fail_on_rows_against_the_paper():
    # LPA's path 2 cm off, PA's only 1.5x LPA's, PA better off the path.
    rows = _trajectory_rows(lpa=(0.02, 0.05, 0.02, 0.015), pa=(0.03, 0.06, 0.01, 0.008))
    assert _verdicts(trajectory.claims(rows)) == [False] * 3


def test_trajectory_claims_undecided_without_rows():
    assert _verdicts(trajectory.claims([])) == [None] * 3


# -- baselines (issue 6) -------------------------------------------------------------------------


def _baseline_rows(lpa, none, gp, truth=0.006, ns=(50, 200, 1000)) -> list[dict]:
    rows = [
        {
            "kind": "truth",
            "arm": "2link",
            "method": "truth",
            "learner": "lwpr",
            "n_train": "10000",
            "rmse": str(truth),
            "success_rate": "1.0",
            "fit_time": "1.0",
        }
    ]
    for method, learner, errs in (("lpa", "lwpr", lpa), ("none", "lwpr", none), ("gp", "", gp)):
        for n, e in zip(ns, errs, strict=True):
            rows.append(
                {
                    "kind": "model",
                    "arm": "2link",
                    "method": "none" if method == "gp" else method,
                    "learner": "gp" if method == "gp" else learner,
                    "n_train": str(n),
                    "rmse": str(e),
                    "success_rate": "1.0",
                    "fit_time": "",
                }
            )
    return rows


def test_baselines_claims_hold_on_rows_like_the_paper():
    # The truth + 10 % is 6.6 mm: LPA reaches it near N = 170, no transfer never; the GP on
    # the N = 50 target points (2 cm) is 2x above LPA's transfer (1 cm).
    rows = _baseline_rows(lpa=(0.01, 0.0062, 0.006), none=(0.05, 0.02, 0.01), gp=(0.02,) * 3)
    assert _verdicts(baselines.claims(rows)) == [True, True]


def test_baselines_claims_fail_on_rows_against_the_paper():
    # No transfer reaches 6.6 mm near N = 150, before LPA (near 170): not 2x later; the GP
    # on 50 target points (5 mm) beats the transfer (1 cm).
    rows = _baseline_rows(lpa=(0.01, 0.0062, 0.006), none=(0.007, 0.0065, 0.006), gp=(0.005,) * 3)
    assert _verdicts(baselines.claims(rows)) == [False, False]


def test_baselines_claim_undecided_when_lpa_never_reaches_the_truth():
    rows = _baseline_rows(lpa=(0.05, 0.03, 0.02), none=(0.05, 0.03, 0.02), gp=(0.02,) * 3)
    assert _verdicts(baselines.claims(rows))[0] is None


# -- hetero (different numbers of joints) --------------------------------------------------------

_MAPPING_METHODS = ("pa", "lpa", "lpa_local", "lpa_full")


def _hetero_rows(executed: dict, model: dict, path: float, ns=(20, 200)) -> list[dict]:
    """Pair ``toy``: `executed` RMSE by mapping, `model` RMSE by method at each of `ns`."""
    rows = []
    for method, errs in model.items():
        for i, n in enumerate(ns):
            row = {
                "pair": "toy",
                "method": f"toy/{method}",
                "mapping": method,
                "n_train": str(n),
                "model_rmse": str(errs[i]),
            }
            if method in executed:
                row["executed_rmse"] = str(executed[method])
                row["mapping_rmse_x"] = "0.0"
            rows.append(row)
    for method in _MAPPING_METHODS:
        rows.append(
            {
                "pair": "toy",
                "method": f"toy/{method}/path",
                "trajectory_rmse": str(path if method == "lpa" else 2 * path),
                "trajectory_max_error": str(3 * path),
            }
        )
    return rows


def test_hetero_claims_hold_on_rows_that_favour_transfer():
    rows = _hetero_rows(
        executed={"pa": 0.02, "lpa": 0.004, "lpa_local": 0.003, "lpa_full": 0.005},
        model={
            "no_transfer": (0.05, 0.02),
            "no_transfer_krr": (0.04, 0.015),
            "pa": (0.03, 0.01),
            "lpa": (0.01, 0.005),
            "lpa_local": (0.01, 0.005),
            "lpa_full": (0.02, 0.01),
        },
        path=0.004,
    )
    claims = hetero.claims(rows)
    assert len(claims) == 8 and _verdicts(claims) == [True] * 8


def test_hetero_claims_fail_on_rows_against_transfer():
    rows = _hetero_rows(
        # Every map above 1 cm; LPA worse than PA; per-cluster worse than global, which is
        # worse than the full widths.
        executed={"pa": 0.015, "lpa": 0.02, "lpa_local": 0.03, "lpa_full": 0.012},
        # Every transfer 2x worse than learning from the target's own rows.
        model={
            "no_transfer": (0.01, 0.005),
            "no_transfer_krr": (0.008, 0.004),
            **{m: (0.02, 0.01) for m in _MAPPING_METHODS},
        },
        path=0.02,
    )
    claims = hetero.claims(rows)
    assert len(claims) == 8 and _verdicts(claims) == [False] * 8


def test_hetero_projection_claims_undecided_when_the_maps_coincide():
    same = 0.004
    rows = _hetero_rows(
        executed={"pa": 0.02, "lpa": same, "lpa_local": same, "lpa_full": same},
        model={m: (0.01, 0.005) for m in ("no_transfer", "no_transfer_krr", *_MAPPING_METHODS)},
        path=0.004,
    )
    by_text = {c.claim.split(": ", 1)[1]: c.holds for c in hetero.claims(rows)}
    assert by_text["per-cluster projections map better than one global projection"] is None
    assert by_text["the shared space helps LPA compared with full-width local maps"] is None


# -- realarms (example-robot-data arms) ----------------------------------------------------------


def _realarms_rows(rmse: dict, max_error: dict, ns=(200, 1000)) -> list[dict]:
    """UR5 -> UR10 same commands, Panda -> UR5 same positions: `rmse[method]` by size."""
    rows = []
    for pair, kind, source in (("ur5_ur10", "joints", "ur5"), ("panda_ur5", "workspace", "panda")):
        for method, errs in rmse.items():
            for i, n in enumerate(ns):
                rows.append(
                    {
                        "pair": pair,
                        "kind": kind,
                        "source": source,
                        "method": method,
                        "n_train": str(n),
                        "rmse": str(errs[i]),
                        "max_error": str(max_error.get(method, (3 * errs[0],) * 2)[i]),
                    }
                )
    return rows


def test_realarms_claims_hold_on_rows_that_meet_the_goals():
    rows = _realarms_rows(
        # The goals on UR5 -> UR10: 3 mm at N = 200, 0.1 mm at N = 1000.
        rmse={
            "auto": (1.5e-3, 5e-5),
            "pa": (1e-2, 1e-2),
            "lpa": (5e-3, 5e-3),
            "target_gp": (3e-3, 1e-4),
        },
        max_error={"auto": (4e-3, 1e-4), "pa": (2e-2, 2e-2)},
    )
    verdicts = _verdicts(realarms.claims(rows))
    # Two goals, three "never worse" comparisons, the maximum error; then three lines of
    # measurements without a verdict (one a pair, where LPA stands).
    assert verdicts == [True] * 6 + [None] * 3


def test_realarms_claims_fail_on_rows_that_miss_the_goals():
    rows = _realarms_rows(
        rmse={
            "auto": (6e-3, 2e-4),  # 2x each goal
            "pa": (3e-3, 1e-4),  # the default 2x worse than PA
            "lpa": (5e-3, 5e-3),
            "target_gp": (3e-3, 1e-4),  # and than the target-only GP
        },
        max_error={"auto": (5e-2, 5e-2), "pa": (2e-2, 2e-2)},
    )
    verdicts = _verdicts(realarms.claims(rows))
    assert verdicts == [False] * 6 + [None] * 3


# -- correspondence (issue 14) -------------------------------------------------------------------


def _correspondence_rows(time_ratio, task_ratio, unpaired_ratio, seconds) -> list[dict]:
    """Twolink, noise 0: found / true RMSE of time and task at N = 1000, found / oracle of
    unpaired at N = 10 000 (its true pairs at half the oracle's RMSE)."""
    rows = []
    for pairing, n, ratio, ref in (
        ("time", 1000, time_ratio, "true"),
        ("task", 1000, task_ratio, "true"),
        ("unpaired", 10_000, unpaired_ratio, "oracle"),
    ):
        refs = {ref: 1.0} if ref == "true" else {"oracle": 1.0, "true": 0.5}
        for kind, rmse in {"found": ratio, **refs}.items():
            for mapping, scale in (("pa", 1.0), ("lpa", 0.1)):
                rows.append(
                    {
                        "setup": "twolink",
                        "pairing": pairing,
                        "n_train": str(n),
                        "noise": "0.0",
                        "kind": kind,
                        "mapping": mapping,
                        "mapping_rmse": str(scale * rmse),
                        "pair_seconds": str(seconds),
                        "ambiguous": "0.0" if pairing == "unpaired" else "",
                    }
                )
    return rows


def test_correspondence_claims_hold_on_rows_that_meet_the_goals():
    # found / true 1.1x (goal 1.2x), found / oracle 1.5x (goal 2x), 10 s (goal 30 s).
    rows = _correspondence_rows(1.1, 1.1, 1.5, 10.0)
    claims = correspondence.claims(rows)
    assert _verdicts(claims) == [True] * 4
    assert "1.10x" in claims[0].measured and "1.50x the oracle" in claims[2].measured


def test_correspondence_claims_fail_on_rows_that_miss_the_goals():
    rows = _correspondence_rows(1.5, 2.4, 3.0, 60.0)
    claims = correspondence.claims(rows)
    assert _verdicts(claims) == [False] * 4
    assert "2.40x" in claims[1].measured and "60.0 s" in claims[3].measured


@pytest.mark.parametrize("module", [twolink, linksweep, threedof, trajectory, hetero])
def test_claims_read_csv_cells_and_values_alike(module):
    # results.csv gives strings, a fresh run numbers: the verdicts must not depend on which.
    builders = {
        twolink: lambda: _twolink_rows(
            gt=0.0061,
            lpa_model=(0.02, 0.0065, 0.0062, 0.0061),
            nt_model=(0.05, 0.03, 0.01, 0.0066),
            pa_map=(0.03, 0.02, 0.02, 0.02),
            lpa_map=(0.02, 0.005, 0.002, 0.001),
            pa_model=(0.03, 0.02, 0.02, 0.02),
        ),
        linksweep: lambda: _sweep_rows(
            on_map=1e-9, on_model=0.001, pa_slope=0.1, lpa_map=0.001, lpa_model=0.005
        ),
        threedof: lambda: _threedof_rows(
            lpa_err=(0.01, 0.002),
            pa_err=(0.02, 0.019),
            lpa_sr=(0.6, 0.9),
            pa_sr=(0.3, 0.3),
            lpa_model=(0.01, 0.005),
            pa_model=(0.03, 0.02),
            nt_model=(0.02, 0.01),
        ),
        trajectory: lambda: _trajectory_rows(
            lpa=(0.005, 0.01, 0.003, 0.002), pa=(0.02, 0.05, 0.01, 0.008)
        ),
        hetero: lambda: _hetero_rows(
            executed={"pa": 0.02, "lpa": 0.004, "lpa_local": 0.003, "lpa_full": 0.005},
            model={
                "no_transfer": (0.05, 0.02),
                "no_transfer_krr": (0.04, 0.015),
                "pa": (0.03, 0.01),
                "lpa": (0.01, 0.005),
                "lpa_local": (0.01, 0.005),
                "lpa_full": (0.02, 0.01),
            },
            path=0.004,
        ),
    }
    text = builders[module]()
    numbers = [
        {
            k: (float(v) if _is_number(v) and k not in ("method", "pair") else v)
            for k, v in r.items()
        }
        for r in text
    ]
    assert _verdicts(module.claims(numbers)) == _verdicts(module.claims(text))


def _is_number(value) -> bool:
    try:
        return not math.isnan(float(value))
    except ValueError:
        return False
