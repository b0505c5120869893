"""Wall time and peak memory of `lpa reproduce` per experiment (BENCHMARKS.md, "Reproduction").

    python bench/bench_reproduce.py --scale quick --jobs 1 2
    python bench/bench_reproduce.py --scale paper --jobs 1 --runs 1 --experiments twolink
    python bench/bench_reproduce.py --scale paper --jobs 1 --runs 1 --experiments linksweep \
        --set 'links = [0.3, 0.6, 1.2]'    # 9 of the 225 arms

Each measurement runs ``lpa reproduce NAME --fresh --quiet`` in a fresh process into a
temporary folder and samples the resident memory of the whole process tree (the main
process and its workers, summed) every 0.1 s; CPU time is user + system of the process
and its workers (robust to other load on the machine, unlike the wall time).
``--runs K`` overrides ``n_runs`` (to time a few paper-scale runs and extrapolate).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil


def _tree_rss(proc: psutil.Process) -> int:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:
            pass
    return total


def measure(name: str, scale: str, jobs: int, runs: int | None, extra: str = "") -> dict:
    """Run one experiment; return wall time (s), peak memory (MiB) and the report path."""
    with tempfile.TemporaryDirectory() as tmp:
        code = "import sys; from local_procrustes.cli import main; sys.exit(main(sys.argv[1:]))"
        cmd = [sys.executable, "-c", code, "reproduce", name]
        cmd += ["--scale", scale, "--jobs", str(jobs), "--out", tmp, "--fresh", "--quiet"]
        if runs is not None or extra:
            config = Path(tmp) / "settings.toml"
            runs_line = f"n_runs = {runs}\n" if runs is not None else ""
            config.write_text(runs_line + extra)
            cmd += ["--config", str(config)]
        cpu_before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        proc = psutil.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        peak = 0
        while proc.poll() is None:
            peak = max(peak, _tree_rss(proc))
            time.sleep(0.1)
        wall = time.perf_counter() - start
        _, err = proc.communicate()
        used = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = used.ru_utime - cpu_before.ru_utime + used.ru_stime - cpu_before.ru_stime
        if proc.returncode:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{err}")
        report = (Path(tmp) / name / "report.md").read_text()
    return {
        "name": name,
        "jobs": jobs,
        "wall_s": wall,
        "cpu_s": cpu,
        "peak_mib": peak / 2**20,
        "report": report,
    }


def main() -> None:
    from local_procrustes import experiments

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", default="quick")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--runs", type=int, default=None)
    parser.add_argument("--experiments", nargs="+", default=experiments.names())
    parser.add_argument("--show-claims", action="store_true")
    parser.add_argument(
        "--set",
        default="",
        help="extra TOML settings, e.g. 'sizes = [500]' (a reduced run to extrapolate from)",
    )
    args = parser.parse_args()
    print("| experiment | scale | runs | jobs | wall time (s) | CPU time (s) | peak memory (MiB) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in args.experiments:
        runs = args.runs or experiments.config_for(name, args.scale).n_runs
        for jobs in args.jobs:
            m = measure(name, args.scale, jobs, args.runs, args.set.replace("\\n", "\n") + "\n")
            print(
                f"| {name} | {args.scale} | {runs} | {jobs} | {m['wall_s']:.1f} | "
                f"{m['cpu_s']:.1f} | {m['peak_mib']:.0f} |",
                flush=True,
            )
            if args.show_claims:
                claims = m["report"].split("## Claims")[1].split("## Results")[0]
                print(claims.strip(), file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
