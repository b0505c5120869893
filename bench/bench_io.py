"""Throughput and peak memory of ``lpa transfer`` on large CSV tables (issue 16).

Writes a CSV of N source rows (q1, q2, x, y of the 2-link arm of Sec. IV-A,
streamed to disk in chunks), fits an LPA model on 200 pairs, then times
``lpa transfer MODEL DATA -o OUT.csv`` in a fresh process per size and reads
its peak resident memory from ``getrusage(RUSAGE_CHILDREN)``. With
``--baseline-src`` the same command also runs with another checkout's
sources (e.g. main before the streaming reader) for a ratio on one machine;
the baseline reads the whole table, so give it the small sizes only.

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_io.py \\
        --rows 1000000 10000000 --baseline-src /tmp/mainsrc/src --baseline-max 1000000
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from local_procrustes.io import TableWriter, open_table

NAMES = ["q1", "q2", "x", "y"]


def two_link(q: np.ndarray, l1: float, l2: float) -> np.ndarray:
    return np.column_stack(
        [
            q,
            l1 * np.cos(q[:, 0]) + l2 * np.cos(q.sum(1)),
            l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(1)),
        ]
    )


def write_source_csv(path: Path, n_rows: int, seed: int = 0, chunk: int = 500_000) -> None:
    rng = np.random.default_rng(seed)
    with TableWriter(path, NAMES) as out:
        for start in range(0, n_rows, chunk):
            q = rng.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(min(chunk, n_rows - start), 2))
            out.write(two_link(q, 0.3, 0.25))


FIT = """
import sys
import numpy as np
from local_procrustes import LocalProcrustes

def two_link(q, l1, l2):
    return np.column_stack([q, l1 * np.cos(q[:, 0]) + l2 * np.cos(q.sum(1)),
                            l1 * np.sin(q[:, 0]) + l2 * np.sin(q.sum(1))])

rng = np.random.default_rng(1)
q = rng.uniform([0.0, 0.0], [np.pi / 2, np.pi], size=(200, 2))
est = LocalProcrustes(latent_dim=3, n_min=7, random_state=0)
est.fit(two_link(q, 0.3, 0.25), two_link(q, 0.6, 0.2))
est.source_columns_ = ["q1", "q2", "x", "y"]
est.target_columns_ = ["tq1", "tq2", "tx", "ty"]
est.save(sys.argv[1])
"""


def fit_model(path: Path, pythonpath: str | None) -> None:
    """The same LPA model (200 pairs), saved by the code under test (its own file format)."""
    env = dict(os.environ, **({"PYTHONPATH": pythonpath} if pythonpath else {}))
    subprocess.run([sys.executable, "-c", FIT, str(path)], env=env, check=True)


def run_child(argv: list[str], pythonpath: str | None) -> tuple[float, float]:
    """Wall seconds and peak RSS (MiB) of one child process."""
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath
    code = "import sys; from local_procrustes.cli import main; sys.exit(main(sys.argv[1:]))"
    # a fresh grandchild per run: RUSAGE_CHILDREN of the wrapper is its own peak only
    wrapper = (
        "import resource, subprocess, sys, time\n"
        "t = time.perf_counter()\n"
        "subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)\n"
        "print(time.perf_counter() - t, "
        "resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", wrapper, sys.executable, "-c", code, *argv],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    seconds, mib = out.stdout.split()
    return float(seconds), float(mib)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, nargs="+", default=[1_000_000])
    parser.add_argument("--baseline-src", help="PYTHONPATH of another checkout's src/")
    parser.add_argument("--baseline-max", type=int, default=1_000_000)
    parser.add_argument("--dir", help="scratch folder (default: a temporary one)")
    args = parser.parse_args()
    print(f"load average: {os.getloadavg()}; {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(dir=args.dir) as scratch:
        scratch = Path(scratch)
        models = {None: scratch / "lpa.npz", args.baseline_src: scratch / "lpa_baseline.npz"}
        for src, path in models.items():  # one entry when there is no baseline
            fit_model(path, src)
        rows = [
            "| rows | file | code | wall (s) | rows/s | peak RSS (MiB) |",
            "|---|---|---|---|---|---|",
        ]
        for n in args.rows:
            data = scratch / f"source_{n}.csv"
            write_source_csv(data, n)
            size = data.stat().st_size / 2**20
            t = time.perf_counter()
            read = sum(len(chunk) for chunk in open_table(data))
            read_rate = read / (time.perf_counter() - t)
            print(f"{n} rows, {size:.0f} MiB: open_table alone {read_rate / 1e6:.2f} M rows/s")
            runs = [("streaming (this tree)", None)]
            if args.baseline_src and n <= args.baseline_max:
                runs.append(("baseline", args.baseline_src))
            for label, src in runs:
                out = scratch / "out.csv"
                argv = ["transfer", str(models[src]), str(data), "-o", str(out)]
                seconds, mib = run_child(argv, src)
                rows.append(
                    f"| {n:,} | {size:.0f} MiB | {label} | {seconds:.1f} | {n / seconds:,.0f} "
                    f"| {mib:.0f} |"
                )
                print(rows[-1], flush=True)
                out.unlink()
            data.unlink()
        print("\n".join(rows))


if __name__ == "__main__":
    main()
