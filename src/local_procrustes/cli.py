"""The ``lpa`` command line: thin, it parses arguments and calls the library."""

from __future__ import annotations

import argparse
import sys


def _demo(args: argparse.Namespace) -> int:
    """Two 2-link arms of Sec. IV-A: mapping RMSE of PA and LPA on transferred points."""
    import numpy as np

    from . import LocalProcrustes, Procrustes
    from .datasets import paired_samples
    from .robots import planar_2link

    source, target = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    Zs, Zt = paired_samples(source, target, args.n_train, random_state=args.seed)
    Zs_test, Zt_test = paired_samples(source, target, 10_000, random_state=args.seed + 1)
    print(f"2-link arms 0.3/0.25 m -> 0.6/0.2 m, {args.n_train} pairs, 10 000 transferred points")
    for name, est in [
        ("PA", Procrustes()),
        ("LPA", LocalProcrustes(latent_dim=3, n_min=7, c_min=1e-3, random_state=args.seed)),
    ]:
        est.fit(Zs, Zt)
        err = est.predict(Zs_test) - Zt_test
        rmse = float(np.sqrt(np.mean(np.sum(err[:, 2:] ** 2, axis=1))))
        extra = f" (K = {est.n_clusters_})" if hasattr(est, "n_clusters_") else ""
        print(f"  {name:4s} end-effector mapping RMSE: {rmse * 1000:8.3f} mm{extra}")
    return 0


def _load_overrides(path: str | None, names: list[str]) -> dict[str, dict]:
    """Per-experiment setting overrides from a TOML file.

    Tables named after an experiment (``[twolink]``) apply to it; top-level
    keys apply to every experiment that is run.
    """
    if path is None:
        return {name: {} for name in names}
    import tomllib

    from .experiments import names as all_names

    with open(path, "rb") as fh:
        data = tomllib.load(fh)
    tables = set(all_names()) | set(names)
    common = {k: v for k, v in data.items() if not (isinstance(v, dict) and k in tables)}
    return {name: {**common, **data.get(name, {})} for name in names}


def _reproduce(args: argparse.Namespace) -> int:
    """Rerun experiments of Sec. IV, write results.csv, figures and report.md per experiment."""
    from pathlib import Path

    from . import experiments
    from .report import build_report, save_experiment, write_index
    from .runner import run_experiments

    names = []
    for name in args.name:  # several names run together on one pool of workers
        for n in experiments.names() if name == "all" else [name]:
            if n not in names:
                names.append(n)
    try:
        overrides = _load_overrides(args.config, names)
        configs = {n: experiments.config_for(n, args.scale, overrides[n]) for n in names}
    except (OSError, ValueError) as err:
        print(f"lpa reproduce: {err}", file=sys.stderr)
        return 2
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lpa",
        description="Transfer robot kinematic models between robots with Local Procrustes "
        "Analysis.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="the built-in two-arm demo")
    demo.add_argument("--n-train", type=_positive_int, default=200)
    demo.add_argument("--seed", type=_non_negative_int, default=0)
    demo.set_defaults(func=_demo)
    _add_reproduce_parser(sub)
    _add_model_parsers(sub)
    _add_pair_parser(sub)
    return parser


def _add_reproduce_parser(sub) -> None:
    from .experiments import names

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
    rep.add_argument("--jobs", type=_positive_int, default=1, help="local worker processes")
    rep.add_argument("--dask", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    rep.add_argument("--fresh", action="store_true", help="ignore cached runs")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument("--seed", type=_non_negative_int, default=0, help="base seed")
    rep.set_defaults(func=_reproduce)


def _columns_arg(text: str | None) -> list[str] | None:
    """``'a,b,3'`` -> ``['a', 'b', '3']`` (names, or 0-based indices)."""
    if text is None:
        return None
    items = [item.strip() for item in text.split(",")]
    if not all(items):
        raise ValueError(f"empty column in {text!r}: give names or indices separated by commas")
    return items


def _model_error(command: str, err: Exception) -> int:
    print(f"lpa {command}: {err}", file=sys.stderr)
    return 2


def _fit_model(args: argparse.Namespace) -> int:
    """``lpa fit``: fit PA or LPA on paired rows of two tables and save the model."""
    import numpy as np

    from .io import read_table

    try:
        Xs, source_names = read_table(args.source, _columns_arg(args.source_columns))
        Xt, target_names = read_table(args.target, _columns_arg(args.target_columns))
        if args.pairs is not None:
            Xs, Xt = _rows_of_pairs(args.pairs, Xs, Xt)
        elif Xs.shape[0] != Xt.shape[0]:
            raise ValueError(
                f"the tables must be row-paired: {args.source} has {Xs.shape[0]} rows and "
                f"{args.target} has {Xt.shape[0]} (or name the pairs with --pairs)"
            )
        if args.method == "auto":
            from .mappings import AutoMapping

            if args.shared_dim is not None:
                raise ValueError("--shared-dim needs --method pa or lpa")
            est = AutoMapping(random_state=args.seed)
        elif args.method == "gp":
            from .mappings import LocalGPMapping

            est = LocalGPMapping(random_state=args.seed)
        elif args.method == "pa":
            from . import Procrustes

            est = Procrustes(shared_dim=args.shared_dim)
        else:
            from . import LocalProcrustes

            est = LocalProcrustes(
                latent_dim=args.latent_dim,
                c_min=args.c_min,
                n_min=args.n_min,
                n_init=args.n_init,
                cluster_error=args.cluster_error,
                shared_dim=args.shared_dim,
                random_state=args.seed,
            )
        est.fit(Xs, Xt)
        est.source_columns_ = list(source_names)
        est.target_columns_ = list(target_names)
        est.save(args.output)
    except (OSError, ValueError, TypeError) as err:
        return _model_error("fit", err)
    err = est.predict(Xs).reshape(Xt.shape) - Xt
    rmse = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    n_clusters = getattr(est, "n_clusters_", None)
    extra = "" if n_clusters is None else f", {n_clusters} clusters"
    if hasattr(est, "best_"):
        extra += f", picked {est.best_} (lpa inspect lists every candidate)"
    print(
        f"fitted {type(est).__name__} on {Xs.shape[0]} pairs{extra}: "
        f"[{', '.join(source_names)}] -> [{', '.join(target_names)}]; "
        f"training RMSE {rmse:.6g}; saved {args.output}"
    )
    return 0


def _load_mapping(path: str):
    from .io import load

    est = load(path)
    is_mapping = hasattr(est, "coef_") or hasattr(est, "copy_from_")
    if not hasattr(est, "n_targets_") or not is_mapping:
        raise ValueError(f"{path} holds a {type(est).__name__}, not a mapping (PA, LPA, GP, auto)")
    return est


def _source_table(est, path: str, columns: str | None):
    """`path` opened in the model's source columns: --columns, else by name, else all."""
    from .io import open_table

    spec = _columns_arg(columns)
    names = getattr(est, "source_columns_", None)
    if spec is None and names is not None:
        header = open_table(path).names  # the header only: nothing else is read
        if all(name in header for name in names):
            spec = names
    table = open_table(path, spec)
    if len(table.names) != est.n_features_in_:
        expected = f" ({', '.join(names)})" if names else ""
        raise ValueError(
            f"{path} gives {len(table.names)} columns ({', '.join(table.names)}), but the model "
            f"maps {est.n_features_in_} source columns{expected}; choose them with --columns"
        )
    return table


def _read_source_rows(est, path: str, columns: str | None):
    """All rows of `path` in the model's source columns (see :func:`_source_table`)."""
    import numpy as np

    return np.concatenate(list(_source_table(est, path, columns)), axis=0)


def _progress(table, label: str):
    """A bar in bytes of the input, on a terminal only (a log file gets no bar)."""
    from tqdm import tqdm

    return tqdm(
        total=table.size,
        unit="B",
        unit_scale=True,
        unit_divisor=1024,
        desc=label,
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
        leave=False,
    )


def _transfer_rows(args: argparse.Namespace) -> int:
    """``lpa transfer``: map source rows with a saved model, optionally gated by support.

    The rows stream through in chunks (:func:`local_procrustes.io.open_table`), so a log of
    any length runs in bounded memory; the output appears only when every row is written.
    """
    import numpy as np

    from .io import TableWriter

    n_rows = n_kept = 0
    try:
        if args.min_support is not None and args.min_log_likelihood is not None:
            raise ValueError("give at most one of --min-support and --min-log-likelihood")
        est = _load_mapping(args.model)
        table = _source_table(est, args.data, args.columns)
        gated = args.min_support is not None or args.min_log_likelihood is not None
        if (gated or args.support) and not hasattr(est, "support"):
            raise ValueError(
                f"{args.model} holds a {type(est).__name__}, which has no support; "
                "--support, --min-support and --min-log-likelihood need an LPA model"
            )
        if gated:
            if args.min_support is not None:
                threshold = est.support_threshold(args.min_support)
                rule = f"the {args.min_support:g} quantile of the training pairs' support"
            else:
                threshold, rule = args.min_log_likelihood, "given"
        names = getattr(est, "target_columns_", None) or [f"t{j}" for j in range(est.n_targets_)]
        if args.support:
            names = [*names, "support"]
        with TableWriter(args.output, names) as writer, _progress(table, "lpa transfer") as bar:
            for X in table:
                out = est.predict(X).reshape(X.shape[0], est.n_targets_)
                keep = slice(None)
                if args.support or gated:
                    log_likelihood = est.support(X).log_likelihood
                if gated:
                    keep = log_likelihood >= threshold
                if args.support:
                    out = np.column_stack([out, log_likelihood])
                writer.write(out[keep])
                n_rows += X.shape[0]
                bar.update(table.position() - bar.n)
        n_kept = writer.n_rows
    except (OSError, ValueError, TypeError) as err:
        return _model_error("transfer", err)
    message = f"transferred {n_kept} of {n_rows} rows to {args.output}"
    if gated:
        message += (
            f" (kept {n_kept / max(n_rows, 1):.1%}: log-likelihood >= {threshold:.6g}, {rule})"
        )
    print(message)
    return 0


def _suggest_rows(args: argparse.Namespace) -> int:
    """``lpa suggest``: which candidate rows to pair (measure on the target) next."""
    import numpy as np

    from .io import write_table

    try:
        est = _load_mapping(args.model)
        if not hasattr(est, "suggest"):
            raise ValueError(
                f"{args.model} holds a {type(est).__name__}; suggest needs an LPA model"
            )
        X = _read_source_rows(est, args.candidates, args.columns)
        idx = est.suggest(args.n, X)
        if args.output is not None:
            names = getattr(est, "source_columns_", None) or [f"c{j}" for j in range(X.shape[1])]
            write_table(args.output, np.column_stack([idx, X[idx]]), ["index", *names])
    except (OSError, ValueError, TypeError) as err:
        return _model_error("suggest", err)
    if args.output is None:
        print("\n".join(str(int(i)) for i in idx))
    else:
        print(f"{len(idx)} suggested rows (0-based indices of {args.candidates}) in {args.output}")
    return 0


def _inspect_model(args: argparse.Namespace) -> int:
    """``lpa inspect``: what a saved model holds: columns, clusters, errors, support."""
    import numpy as np

    try:
        est = _load_mapping(args.model)
    except (OSError, ValueError, TypeError) as err:
        return _model_error("inspect", err)
    source = getattr(est, "source_columns_", None)
    target = getattr(est, "target_columns_", None)
    lines = [
        f"{args.model}: {type(est).__name__}",
        f"  source: {est.n_features_in_} columns" + (f" ({', '.join(source)})" if source else ""),
        f"  target: {est.n_targets_} columns" + (f" ({', '.join(target)})" if target else ""),
    ]
    params = est.get_params()
    lines.append("  parameters: " + ", ".join(f"{k}={v!r}" for k, v in sorted(params.items())))
    if hasattr(est, "validation_rmse_"):
        n_val = est.n_validation_
        how = (
            f"by the error on {n_val} held-out pairs ({est.n_splits} folds)"
            if n_val
            else "too few pairs to hold out"
        )
        lines.append(f"  picked: {est.best_} ({type(est.estimator_).__name__}), {how}")
        for name, rmse in sorted(est.validation_rmse_.items(), key=lambda item: item[1]):
            mark = " <- picked" if name == est.best_ else ""
            lines.append(
                f"    {name:<12} validation RMSE {rmse:.6g}, max error "
                f"{est.validation_max_error_[name]:.6g}{mark}"
            )
        est = est.estimator_
    if hasattr(est, "length_scales_"):
        copied = [int(c) for c in np.flatnonzero(est.copy_from_ >= 0)]
        n_experts, size = est.expert_index_.shape
        lines.append(
            f"  GP: base {est.base_}, {n_experts} expert(s) of {size} pairs, copied target "
            f"columns {copied or 'none'}, support radius {est.support_radius_:.4g}"
        )
    if hasattr(est, "cluster_errors_"):
        errors = est.cluster_errors_
        lines.append(f"  clusters: {est.n_clusters_}")
        counts = getattr(est, "pair_counts_", None)
        if counts is not None:
            lines.append(
                f"  pairs seen: {counts.sum():.0f}; per cluster min / median / max "
                f"{counts.min():.0f} / {np.median(counts):.0f} / {counts.max():.0f}"
            )
        above = int(np.sum(errors > est.c_min))
        lines.append(
            f"  cluster errors c_k ({est.cluster_error}): min {errors.min():.3g}, median "
            f"{np.median(errors):.3g}, max {errors.max():.3g}; {above} above c_min = {est.c_min:g}"
        )
        levels = getattr(est, "support_quantiles_", None)
        if levels is not None:
            picks = ", ".join(
                f"{q:g}: {est.support_threshold(q):.4g}" for q in (0.01, 0.05, 0.25, 0.5)
            )
            lines.append(f"  support of the training pairs (log-likelihood quantiles): {picks}")
    print("\n".join(lines))
    return 0


def _add_model_parsers(sub) -> None:
    """``fit``, ``transfer``, ``suggest`` and ``inspect`` on the user's own data."""
    cols = "comma-separated column names or 0-based indices"
    fit = sub.add_parser(
        "fit",
        help="fit a mapping (PA or LPA) on paired rows of two CSV/NPY tables",
        description="Fit a mapping from the rows of SOURCE to the paired (same row) rows of "
        "TARGET and save it. Tables are CSV with a header line or .npy arrays.",
    )
    fit.add_argument("source", help="source rows (CSV with header, or .npy)")
    fit.add_argument("target", help="target rows, row-paired with SOURCE (may be the same file)")
    fit.add_argument("-o", "--output", required=True, help="model file to write (.npz)")
    fit.add_argument("--source-columns", metavar="COLS", help=f"source columns ({cols})")
    fit.add_argument("--target-columns", metavar="COLS", help=f"target columns ({cols})")
    fit.add_argument(
        "--method",
        choices=["auto", "lpa", "pa", "gp"],
        default="auto",
        help="auto (default): the lowest error on held-out folds of the pairs among PA, LPA "
        "and GP-corrected maps (lpa inspect lists them); lpa: the paper's LPA (the LPA options "
        "below apply to it only); pa; gp: a base map plus local GP experts",
    )
    fit.add_argument("--latent-dim", type=_positive_int, default=None, help="PCA latent width")
    fit.add_argument("--c-min", type=_number, default=1e-3, help="split threshold c_min (eq. 8)")
    fit.add_argument("--n-min", type=_positive_int, default=None, help="minimum cluster size")
    fit.add_argument("--n-init", type=_positive_int, default=3)
    fit.add_argument("--cluster-error", choices=["rmse", "paper"], default="rmse")
    fit.add_argument(
        "--shared-dim",
        type=_positive_int,
        default=None,
        help="width of a shared PCA space, for sides of different widths",
    )
    fit.add_argument("--seed", type=_non_negative_int, default=0, help="random_state")
    fit.add_argument(
        "--pairs",
        metavar="PAIRS.csv",
        help="fit on the rows these pairs name (columns source_row,target_row, as written "
        "by lpa pair; optional source_position,target_position: fractional rows, read by "
        "a local polynomial between the table's rows) instead of pairing the rows by position",
    )
    fit.set_defaults(func=_fit_model)

    tr = sub.add_parser(
        "transfer",
        help="map source rows with a saved model",
        description="Map the source rows of DATA into the target space and write them, with "
        "a header in the target's column order.",
    )
    tr.add_argument("model")
    tr.add_argument("data", help="source rows (CSV with header, or .npy)")
    tr.add_argument("-o", "--output", required=True, help="CSV (or .npy) to write")
    tr.add_argument("--columns", metavar="COLS", help=f"source columns of DATA ({cols})")
    tr.add_argument(
        "--min-support",
        type=_unit_float,
        metavar="Q",
        help="drop rows whose support is below the Q quantile (0..1) of the training pairs'",
    )
    tr.add_argument(
        "--min-log-likelihood", type=_number, metavar="V", help="drop rows with support below V"
    )
    tr.add_argument(
        "--support", action="store_true", help="add a last column 'support' (log-likelihood)"
    )
    tr.set_defaults(func=_transfer_rows)

    sg = sub.add_parser(
        "suggest",
        help="which candidate rows to measure on the target next",
        description="Print the 0-based indices of the N rows of CANDIDATES (source rows that "
        "could be paired) most worth measuring on the target next.",
    )
    sg.add_argument("model")
    sg.add_argument("candidates", help="candidate source rows (CSV with header, or .npy)")
    sg.add_argument("-n", type=_positive_int, required=True, help="number of rows to suggest")
    sg.add_argument("--columns", metavar="COLS", help=f"source columns of CANDIDATES ({cols})")
    sg.add_argument("-o", "--output", help="write index and rows to this CSV instead")
    sg.set_defaults(func=_suggest_rows)

    ins = sub.add_parser("inspect", help="summarise a saved model")
    ins.add_argument("model")
    ins.set_defaults(func=_inspect_model)


def _rows_of_pairs(path: str, Xs, Xt):
    """The rows of two tables that the pairs file at `path` names (``lpa fit --pairs``)."""
    import numpy as np

    from .io import read_table

    data, names = read_table(path)
    cols = [names.index(c) for c in ("source_row", "target_row") if c in names]
    if len(cols) != 2:
        if data.shape[1] < 2:
            raise ValueError(f"{path} must have columns source_row,target_row (from lpa pair)")
        cols = [0, 1]
    idx = data[:, cols]
    if np.any(idx != np.round(idx)):
        raise ValueError(f"{path}: row indices must be whole numbers")
    idx = idx.astype(np.int64)
    for k, (label, n) in enumerate((("source", Xs.shape[0]), ("target", Xt.shape[0]))):
        bad = (idx[:, k] < 0) | (idx[:, k] >= n)
        if bad.any():
            line = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{path}, pair {line + 1}: {label} row {idx[line, k]} is outside the {n} data "
                f"rows of the {label} table (0-based indices)"
            )
    rows = [Xs[idx[:, 0]], Xt[idx[:, 1]]]
    # Sub-sample pairs (lpa pair --by time): read the table between its rows there.
    from .correspondence import interpolate_rows

    for k, (label, X) in enumerate((("source", Xs), ("target", Xt))):
        if f"{label}_position" not in names:
            continue
        u = data[:, names.index(f"{label}_position")]
        bad = ~np.isfinite(u) | (u < 0) | (u > X.shape[0] - 1)
        if bad.any():
            line = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"{path}, pair {line + 1}: {label}_position {u[line]:g} is outside the "
                f"{X.shape[0]} data rows of the {label} table (0-based, 0 .. {X.shape[0] - 1})"
            )
        rows[k] = interpolate_rows(X, u)
    return rows[0], rows[1]


def _match_arg(text: str | None):
    """``'a,b:c,d'`` -> (['a', 'b'], ['c', 'd'])."""
    if text is None:
        return None
    if text.count(":") != 1:
        raise ValueError(f"--match must be S_COLS:T_COLS (one ':'); got {text!r}")
    left, right = text.split(":")
    return _columns_arg(left), _columns_arg(right)


def _smooth_arg(text: str):
    """``--smooth``: 'auto', 'none' or a window (pair_by_time checks the window)."""
    if text in ("auto", "none"):
        return None if text == "none" else text
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"--smooth must be auto, none or an odd window; got {text!r}") from None


def _pair_rows(args: argparse.Namespace) -> int:
    """``lpa pair``: find pairs of rows of two logs, write source_row,target_row,confidence."""
    from .correspondence import pair_by_task_space, pair_by_time, pair_unpaired
    from .io import read_table, write_table

    try:
        Xs, s_names = read_table(args.source, _columns_arg(args.source_columns))
        Xt, t_names = read_table(args.target, _columns_arg(args.target_columns))
        if args.by == "unpaired":
            if args.match is not None:
                raise ValueError(
                    "--match is for --by time and --by task; unpaired logs share "
                    "no columns (choose them with --source/--target-columns)"
                )
            found = pair_unpaired(
                Xs,
                Xt,
                soft=args.soft,
                alignment=args.alignment,
                n_jobs=args.jobs,
                random_state=args.seed,
            )
        else:
            match = _match_arg(args.match)
            if match is None:
                common = [n for n in s_names if n in t_names]
                if not common:
                    raise ValueError(
                        f"{args.source} and {args.target} have no column names in common; "
                        "name the compared columns with --match S_COLS:T_COLS"
                    )
                match = (common, common)
            if len(match[0]) != len(match[1]):
                raise ValueError(
                    f"--match compares {len(match[0])} source with {len(match[1])} target "
                    "columns; give as many on each side"
                )
            S = _columns_of(Xs, s_names, match[0], args.source)
            T = _columns_of(Xt, t_names, match[1], args.target)
            if args.by == "time":
                found = pair_by_time(
                    S,
                    T,
                    max_offset=args.max_offset,
                    interpolate=not args.no_interpolate,
                    smooth=_smooth_arg(args.smooth),
                )
            else:
                if args.tol is None:
                    raise ValueError("--by task needs --tol, the largest distance of a pair")
                found = pair_by_task_space(S, T, args.tol, ratio=args.ratio)
        write_table(args.output, found.as_table(), found.table_columns)
    except (OSError, ValueError, TypeError) as err:
        return _model_error("pair", err)
    others = found.info.get("ambiguous") or []
    if others:
        print(
            "lpa pair: warning: the two clouds fit another alignment as well, which pairs the "
            "rows differently (a symmetry of the workspace?); these pairs may be its mirror "
            f"image: --alignment {others[0]} writes it",
            file=sys.stderr,
        )
    print(
        f"{len(found)} pairs ({args.by}): {found.fraction_source:.1%} of the {found.n_source} "
        f"source rows and {found.fraction_target:.1%} of the {found.n_target} target rows "
        f"matched; wrote {args.output}"
    )
    return 0


def _columns_of(X, names: list[str], wanted: list[str], path: str):
    """Columns `wanted` (names or 0-based indices) of the already chosen columns of a table."""
    idx = []
    for item in wanted:
        if item in names:
            idx.append(names.index(item))
        elif item.lstrip("-").isdigit() and -len(names) <= int(item) < len(names):
            idx.append(int(item) % len(names))
        else:
            raise ValueError(
                f"{path} has no column {item!r} among the columns taking part ({', '.join(names)})"
            )
    return X[:, idx]


def _add_pair_parser(sub) -> None:
    cols = "comma-separated column names or 0-based indices"
    pair = sub.add_parser(
        "pair",
        help="find pairs of rows of two robots' logs (by time, by task space, or unpaired)",
        description="Pair the rows of a source robot's log with those of a target robot's log, "
        "recorded separately, and write source_row,target_row,confidence (0-based data rows, "
        "one line a pair; --by time adds source_position,target_position, the fractional "
        "rows of the sub-sample alignment) for lpa fit --pairs.",
    )
    pair.add_argument("source", help="source log (CSV with header, or .npy)")
    pair.add_argument("target", help="target log (CSV with header, or .npy)")
    pair.add_argument(
        "--by",
        choices=["time", "task", "unpaired"],
        required=True,
        help="time: the same task at other speeds (DTW); task: positions in a shared frame; "
        "unpaired: no shared signal (Gromov-Wasserstein, then mapping refinement)",
    )
    pair.add_argument("-o", "--output", required=True, help="pairs CSV to write")
    pair.add_argument("--source-columns", metavar="COLS", help=f"source columns ({cols})")
    pair.add_argument("--target-columns", metavar="COLS", help=f"target columns ({cols})")
    pair.add_argument(
        "--match",
        metavar="S_COLS:T_COLS",
        help="source columns compared with target columns (time, task); default: the "
        "columns whose names appear in both tables",
    )
    pair.add_argument("--tol", type=float, help="task: largest distance of a pair (required)")
    pair.add_argument(
        "--ratio", type=_unit_float, default=0.8, help="task: ratio test (1 disables it)"
    )
    pair.add_argument(
        "--max-offset",
        type=_unit_float,
        default=0.25,
        help="time: share of each log at either end that may lie outside the other",
    )
    pair.add_argument(
        "--no-interpolate",
        action="store_true",
        help="time: whole rows only (default: also write source_position,target_position, "
        "the fractional rows of the sub-sample alignment, which lpa fit --pairs reads)",
    )
    pair.add_argument(
        "--smooth",
        default="auto",
        help="time: smoothing of the compared columns to find the alignment (the rows stay "
        "raw): auto (from each log's noise; noise-free logs untouched), none, or an odd "
        "window of at least 5 rows",
    )
    pair.add_argument("--soft", action="store_true", help="unpaired: 5 weighted pairs a row")
    pair.add_argument("--seed", type=_non_negative_int, default=0, help="unpaired: random_state")
    pair.add_argument(
        "--alignment",
        type=_non_negative_int,
        default=0,
        help="unpaired: which refined alignment to continue, in order of residual (0: the "
        "best; when another fits as well, a warning names its K)",
    )
    pair.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        help="unpaired: threads of the nearest-neighbour queries (the pairs do not depend on it)",
    )
    pair.set_defaults(func=_pair_rows)


# Argument types raise ArgumentTypeError: argparse then prints "argument --n-min: expected
# a positive integer, got 'abc'" instead of naming the function ("invalid _positive_int value").
def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _unit_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a quantile in [0, 1], got {text!r}")
    return value


def _integer(text: str, low: int, what: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = low - 1
    if value < low:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    return _integer(text, 1, "a positive integer")


def _non_negative_int(text: str) -> int:
    return _integer(text, 0, "a non-negative integer")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
