"""``lpa reproduce``: rerun the paper's experiments, write results, figures and reports."""

from __future__ import annotations

import argparse

from ._common import fail, non_negative_int, positive_int


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``reproduce`` to the sub-commands `sub`."""
    from ..experiments import names

    rep = sub.add_parser(
        "reproduce",
        help="rerun the paper's experiments (Sec. IV): results.csv, figures, report.md",
        description="Rerun an experiment of Sec. IV of the paper, or all of them. Finished "
        "runs are cached in OUT/NAME/cache, so an interrupted command resumes.",
    )
    rep.add_argument(
        "name",
        nargs="+",
        choices=[*names(), "all"],
        metavar="NAME",
        help=f"experiment(s) to run: {', '.join(names())}, or all",
    )
    rep.add_argument("--scale", choices=["quick", "paper", "tiny"], default="quick")
    rep.add_argument("--config", metavar="FILE.toml", help="TOML file overriding settings")
    rep.add_argument("--out", default="results", help="output folder (default: results/)")
    rep.add_argument("--jobs", type=positive_int, default=1, help="local worker processes")
    rep.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    rep.add_argument("--fresh", action="store_true", help="ignore cached runs")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument("--seed", type=non_negative_int, default=0, help="base seed")
    return rep


def load_overrides(path: str | None, names: list[str]) -> dict[str, dict]:
    """Per-experiment setting overrides from a TOML file.

    Tables named after an experiment (``[twolink]``) apply to it; top-level
    keys apply to every experiment that is run.
    """
    if path is None:
        return {name: {} for name in names}
    import tomllib

    from ..experiments import names as all_names

    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    tables = set(all_names()) | set(names)
    common = {k: v for k, v in data.items() if not (isinstance(v, dict) and k in tables)}
    return {name: {**common, **data.get(name, {})} for name in names}


def run(args: argparse.Namespace) -> int:
    """Rerun experiments of Sec. IV, write results.csv, figures and report.md per experiment."""
    from pathlib import Path

    from .. import experiments
    from ..report import build_report, save_experiment, write_index
    from ..runner import run_experiments

    names = []
    for name in args.name:  # several names run together on one pool of workers
        for n in experiments.names() if name == "all" else [name]:
            if n not in names:
                names.append(n)
    try:
        overrides = load_overrides(args.config, names)
        configs = {n: experiments.config_for(n, args.scale, overrides[n]) for n in names}
    except (OSError, ValueError) as err:
        return fail("reproduce", err)
    out = Path(args.out)
    results = run_experiments(
        configs,
        base_seed=args.seed,
        cache_dirs={name: out / name / "cache" for name in names},
        jobs=args.jobs,
        dask_address=args.dask,
        fresh=args.fresh,
        progress=not args.quiet,
    )
    reports = []
    for name, result in results.items():
        folder = save_experiment(result, out, base_seed=args.seed, scale=args.scale)
        reports.append(build_report(name, folder))
        if not args.quiet:
            print(f"{name}: {result.n_computed} task(s) computed, {result.n_cached} from the cache")
    if len(names) > 1:
        reports.append(write_index(out, names))
    print(f"report: {reports[-1]}")
    return 0
