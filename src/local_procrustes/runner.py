"""Run an experiment's runs: seeds, an on-disk cache, resume, local processes or Dask.

Every run of an experiment is a pure function of its config and seed, so the
runner is free to decide where it runs:

- seeds: run ``i`` gets ``SeedSequence(base_seed).spawn(n_runs)[i]`` as an integer,
  so the same base seed gives the same numbers serially, with ``jobs > 1``
  (joblib processes) and on a Dask cluster (``dask_address``);
- cache: each finished run is written atomically (temporary file + rename) to
  ``out_dir/NAME/cache/<key>.json``, the key a hash of the experiment, its config,
  the seed and the package's source code, so an interrupted run resumes where it
  stopped and a changed code base recomputes; ``fresh=True`` ignores (and
  overwrites) the cache;
- threads: every run executes with BLAS thread pools limited to one thread
  (threadpoolctl), which avoids oversubscription with several workers on few cores
  and makes the floating-point reductions, hence the numbers, the same everywhere.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import __version__
from . import experiments as _experiments
from ._serialization import atomic_write_bytes

LEADING_COLUMNS = (
    "experiment",
    "method",
    "n_train",
    "run",
    "seed",
    "mapping_rmse",
    "model_rmse",
    "success_rate",
)
"""First columns of every results.csv, in this order; other columns follow."""


@dataclass(frozen=True)
class Task:
    """One unit of work: a run (``kind='run'``) or the artefacts (``kind='artefacts'``)."""

    experiment: str
    kind: str
    index: int
    seed: int
    key: str


def run_seeds(base_seed: int, n_runs: int) -> list[int]:
    """Per-run integer seeds derived from one base seed with NumPy's SeedSequence.

    Parameters
    ----------
    base_seed : int
        Non-negative base seed.
    n_runs : int

    Returns
    -------
    list of int
        ``n_runs`` seeds; the first ``k`` do not depend on ``n_runs``.
    """
    children = np.random.SeedSequence(base_seed).spawn(n_runs)
    return [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]


def config_dict(config) -> dict[str, Any]:
    """A config dataclass as a JSON-compatible dict."""
    return json.loads(json.dumps(dataclasses.asdict(config), sort_keys=True, default=str))


@functools.cache
def code_fingerprint() -> str:
    """Hash of the package's source files: cached runs of older code are not reused."""
    digest = hashlib.sha256(__version__.encode())
    root = Path(__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_key(experiment: str, config, seed: int, kind: str = "run") -> str:
    """Hash of everything a run's result depends on: experiment, config, seed and code."""
    payload = json.dumps(
        {
            "experiment": experiment,
            "config": config_dict(config),
            "seed": seed,
            "kind": kind,
            "code": code_fingerprint(),
        },
        sort_keys=True,
    )
    return hashlib.sha256(payload.encode()).hexdigest()[:24]


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write `text` to `path` atomically (a reader sees the old file or the new one)."""

    def write(handle) -> None:
        # The text layer of open(path, "w"): the locale's encoding and newline translation.
        text_handle = io.TextIOWrapper(handle)
        text_handle.write(text)
        text_handle.flush()
        text_handle.detach()  # leave `handle` open for atomic_write_bytes to sync and close

    atomic_write_bytes(path, write)


def atomic_save_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray]) -> None:
    """Save arrays as an ``.npz`` atomically (never pickled)."""
    atomic_write_bytes(path, lambda handle: np.savez(handle, **arrays))


def execute(experiment: str, config, kind: str, seed: int):
    """Run one task in the current process with single-threaded BLAS.

    The worker entry point for every backend; module-level so that it pickles.
    """
    from ._threads import limit_threads

    module = _experiments.get(experiment)
    with limit_threads(1):
        if kind == "artefacts":
            return module.artefacts(config, seed)
        return module.run(config, seed)


def _tag_rows(experiment: str, rows: list[dict], index: int, seed: int) -> list[dict]:
    return [{"experiment": experiment, **row, "run": index, "seed": seed} for row in rows]


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"a row value of type {type(value).__name__} cannot be saved: {value!r}")


class _Cache:
    def __init__(self, directory: Path):
        self.directory = directory

    def path(self, task: Task) -> Path:
        suffix = "npz" if task.kind == "artefacts" else "json"
        return self.directory / f"{task.kind}-{task.index:04d}-{task.key}.{suffix}"

    def load(self, task: Task):
        path = self.path(task)
        if not path.exists():
            return None
        try:
            if task.kind == "artefacts":
                with np.load(path, allow_pickle=False) as data:
                    return {k: data[k] for k in data.files}
            return json.loads(path.read_text())["rows"]
        except (OSError, ValueError, KeyError):
            return None  # unreadable: recompute

    def store(self, task: Task, result) -> None:
        if task.kind == "artefacts":
            atomic_save_npz(self.path(task), result)
        else:
            text = json.dumps(
                {"key": task.key, "seed": task.seed, "rows": result}, default=_jsonable
            )
            atomic_write_text(self.path(task), text)


def _backend_results(
    tasks: list[Task], configs: dict[str, Any], jobs: int, dask_address: str | None
) -> Iterable[tuple[Task, Any]]:
    """Yield (task, result) as tasks finish, in any order."""
    if dask_address:
        try:
            from distributed import Client, as_completed
        except ImportError as err:  # pragma: no cover - the extra is installed in CI
            raise ImportError(
                "--dask needs the optional extra: pip install 'local-procrustes[dask]'"
            ) from err
        client = dask_address if isinstance(dask_address, Client) else Client(dask_address)
        try:
            futures = {
                client.submit(
                    execute,
                    t.experiment,
                    configs[t.experiment],
                    t.kind,
                    t.seed,
                    key=f"lpa-{t.experiment}-{t.kind}-{t.index}-{t.key}",
                    pure=False,
                ): t
                for t in tasks
            }
            for future in as_completed(futures):
                yield futures[future], future.result()
        finally:
            if client is not dask_address:
                client.close()
        return
    if jobs == 1:
        for t in tasks:
            yield t, execute(t.experiment, configs[t.experiment], t.kind, t.seed)
        return
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=jobs, return_as="generator_unordered", backend="loky")
    calls = (delayed(_execute_task)(t, configs[t.experiment]) for t in tasks)
    yield from parallel(calls)


def _execute_task(task: Task, config) -> tuple[Task, Any]:
    return task, execute(task.experiment, config, task.kind, task.seed)


@dataclass
class ExperimentResult:
    """Rows and artefacts of one experiment, and how many runs came from the cache."""

    name: str
    config: Any
    rows: list[dict]
    artefacts: dict[str, np.ndarray] | None
    n_cached: int
    n_computed: int


def _tasks(name: str, config, base_seed: int) -> list[Task]:
    module = _experiments.get(name)
    seeds = run_seeds(base_seed, config.n_runs)
    tasks = []
    if hasattr(module, "artefacts") and seeds:
        # First: cheap, and the figures that need them can be drawn after any interruption.
        tasks.append(Task(name, "artefacts", 0, seeds[0], cache_key(name, config, seeds[0], "a")))
    tasks += [
        Task(name, "run", i, s, cache_key(name, config, s, "run")) for i, s in enumerate(seeds)
    ]
    return tasks


def _longest_first(tasks: list[Task]) -> list[Task]:
    """`tasks` with the runs of the costliest experiments first (artefacts before all runs).

    Two workers finish a batch of runs soonest when the long ones start first
    (longest-processing-time scheduling): otherwise the last experiment's long
    runs start when the rest is done and the batch ends with one busy worker.
    The cost is an experiment module's ``RUN_COST`` (CPU seconds of one run at
    paper scale, a rough figure; 0 when absent). The order changes when a run
    starts, never its numbers (each run is a pure function of config and seed).
    """

    def cost(task: Task) -> float:
        if task.kind != "run":
            return math.inf
        return float(getattr(_experiments.get(task.experiment), "RUN_COST", 0.0))

    return sorted(tasks, key=cost, reverse=True)


def run_experiments(
    configs: dict[str, Any],
    *,
    base_seed: int = 0,
    cache_dirs: dict[str, str | os.PathLike] | None = None,
    jobs: int = 1,
    dask_address=None,
    fresh: bool = False,
    progress: bool = True,
) -> dict[str, ExperimentResult]:
    """Run (or resume) every run of several experiments on one pool of workers.

    The runs of all experiments share the workers, so a one-run experiment does
    not leave the other workers idle.

    Parameters
    ----------
    configs : dict
        Experiment name (see :mod:`local_procrustes.experiments`) -> its config;
        ``config.n_runs`` runs are made of each.
    base_seed : int, default=0
        Base of the per-run seeds (:func:`run_seeds`), the same for every experiment.
    cache_dirs : dict, optional
        Experiment name -> folder where its finished runs are cached; experiments
        not in it (or None) are not cached.
    jobs : int, default=1
        Local worker processes (joblib); ignored with `dask_address`.
    dask_address : str or distributed.Client, optional
        Address of a Dask scheduler (``tcp://host:8786``) or a client.
    fresh : bool, default=False
        Ignore cached runs (they are recomputed and overwritten).
    progress : bool, default=True
        Show tqdm bars: one over the experiments, one over each experiment's runs.

    Returns
    -------
    dict
        Experiment name -> :class:`ExperimentResult`, rows in run order, each
        tagged with ``experiment``, ``run`` and ``seed``.
    """
    from tqdm.auto import tqdm

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1; got {jobs!r}.")
    if base_seed < 0:
        raise ValueError(f"the base seed must be >= 0; got {base_seed}.")
    cache_dirs = cache_dirs or {}
    tasks = {name: _tasks(name, config, base_seed) for name, config in configs.items()}
    caches = {
        name: _Cache(Path(cache_dirs[name])) if cache_dirs.get(name) is not None else None
        for name in configs
    }
    done: dict[tuple[str, str, int], Any] = {}
    n_cached = dict.fromkeys(configs, 0)
    for name, cache in caches.items():
        if cache is None or fresh:
            continue
        for t in tasks[name]:
            hit = cache.load(t)
            if hit is not None:
                done[(name, t.kind, t.index)] = hit
                n_cached[name] += 1
    pending = _longest_first(
        [t for name in configs for t in tasks[name] if (name, t.kind, t.index) not in done]
    )
    several = len(configs) > 1
    outer = tqdm(
        total=len(configs), desc="experiments", unit="exp", disable=not (progress and several)
    )
    bars = {
        name: tqdm(
            total=len(tasks[name]),
            initial=n_cached[name],
            desc=f"{name} runs",
            unit="task",
            disable=not progress,
            position=i + 1 if several else 0,
            leave=not several,
        )
        for i, name in enumerate(configs)
    }
    left = {name: len(tasks[name]) - n_cached[name] for name in configs}
    outer.update(sum(1 for n in left.values() if n == 0))
    try:
        for task, result in _backend_results(pending, configs, jobs, dask_address):
            name = task.experiment
            if caches[name] is not None:
                caches[name].store(task, result)
            done[(name, task.kind, task.index)] = result
            bars[name].update(1)
            left[name] -= 1
            if left[name] == 0:
                outer.update(1)
    finally:
        for bar in bars.values():
            bar.close()
        outer.close()
    results = {}
    for name, config in configs.items():
        rows = []
        for t in tasks[name]:
            if t.kind == "run":
                rows += _tag_rows(name, done[(name, "run", t.index)], t.index, t.seed)
        results[name] = ExperimentResult(
            name,
            config,
            rows,
            done.get((name, "artefacts", 0)),
            n_cached[name],
            len(tasks[name]) - n_cached[name],
        )
    return results


def run_experiment(
    name: str,
    config,
    *,
    base_seed: int = 0,
    cache_dir: str | os.PathLike | None = None,
    jobs: int = 1,
    dask_address=None,
    fresh: bool = False,
    progress: bool = True,
) -> ExperimentResult:
    """Run (or resume) every run of one experiment; see :func:`run_experiments`.

    Parameters
    ----------
    name : str
        A registered experiment.
    config : Config
        Its config.
    cache_dir : path, optional
        Where its finished runs are cached; None: no cache.
    base_seed, jobs, dask_address, fresh, progress
        As for :func:`run_experiments`.

    Returns
    -------
    ExperimentResult
    """
    _experiments.get(name)  # a clear error for an unknown name
    return run_experiments(
        {name: config},
        base_seed=base_seed,
        cache_dirs={name: cache_dir},
        jobs=jobs,
        dask_address=dask_address,
        fresh=fresh,
        progress=progress,
    )[name]


def column_order(rows: list[dict]) -> list[str]:
    """The leading columns, then every other column in order of first appearance."""
    columns = list(LEADING_COLUMNS)
    for row in rows:
        for key in row:
            if key not in columns:
                columns.append(key)
    return columns


__all__ = [
    "LEADING_COLUMNS",
    "ExperimentResult",
    "atomic_save_npz",
    "atomic_write_text",
    "cache_key",
    "column_order",
    "config_dict",
    "execute",
    "run_experiment",
    "run_experiments",
    "run_seeds",
]
