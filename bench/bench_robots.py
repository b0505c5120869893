"""Benchmark of local_procrustes.robots and datasets: FK, Jacobians, IK, workspace pairs.

Usage: .venv/bin/python bench/bench_robots.py [--quick]

Prints Markdown tables for the "Robots" section of BENCHMARKS.md. Each time is
the best of `repeat` runs (wall clock, after a warm-up call, so numba's compile
time is excluded and reported once separately). The baseline for FK is a plain
Python loop over configurations multiplying the 4×4 DH matrices, run in the
same process on a subset and scaled linearly to 100 000.
"""

from __future__ import annotations

import argparse
import time
from math import pi

import numpy as np

from local_procrustes.datasets import workspace_pairs, workspace_samples
from local_procrustes.robots import arm_3dof, panda, planar_2link, puma560, solve_ik, ur5, ur10

ARMS = {
    "planar_2link (0.3, 0.25)": lambda: planar_2link(0.3, 0.25),
    "arm_3dof (0.3, 0.25)": lambda: arm_3dof(0.3, 0.25),
    "puma560": puma560,
    "ur5": ur5,
    "ur10": ur10,
    "panda": panda,
}


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def loop_fk(arm, q: np.ndarray) -> np.ndarray:
    """The naive baseline: one configuration at a time, 4×4 products per DH row."""
    out = np.empty((q.shape[0], 3))
    for k, qk in enumerate(q):
        T = arm._fixed[0].copy()
        for i, qi in enumerate(qk):
            c, s = np.cos(qi), np.sin(qi)
            M = np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            T = T @ M @ arm._fixed[i + 1]
        out[k] = T[:3, 3]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and pairs")
    args = parser.parse_args()
    repeat = 3 if args.quick else 7
    n_fk = 100_000
    n_loop = 2_000

    t0 = time.perf_counter()
    warm = arm_3dof(0.3, 0.25)
    solve_ik(warm, warm.fk(warm.sample(2, 0)), warm.sample(2, 1))
    solve_ik(warm, warm.fk(warm.sample(2, 0)), warm.sample(1, 1)[0])
    print(f"numba compile/load of the IK kernels: {time.perf_counter() - t0:.2f} s\n")

    print(
        "| arm | joints | FK 100k (ms) | loop FK 100k, extrapolated (ms) | speed-up "
        "| Jacobian 100k (ms) |"
    )
    print("|---|---|---|---|---|---|")
    for name, make in ARMS.items():
        arm = make()
        q = arm.sample(n_fk, random_state=0)
        t_fk = best_of(lambda arm=arm, q=q: arm.fk(q), repeat)
        t_jac = best_of(lambda arm=arm, q=q: arm.jacobian(q), repeat)
        t_loop = best_of(lambda arm=arm, q=q: loop_fk(arm, q[:n_loop]), 2) * n_fk / n_loop
        np.testing.assert_allclose(
            loop_fk(arm, q[:50])[:, : arm.n_outputs], arm.fk(q[:50]), atol=1e-12
        )
        print(
            f"| {name} | {arm.n_joints} | {t_fk * 1e3:.1f} | {t_loop * 1e3:.0f} | "
            f"{t_loop / t_fk:.0f}x | {t_jac * 1e3:.1f} |"
        )

    print(
        "\nIK (tol 1e-10 m). Batch: 2000 random reachable targets, seeds = true configuration "
        "+ N(0, 0.2 rad) noise, or uniform random seeds (3 restarts). Trajectory: 200 points, "
        "the image of a joint-space ellipse (amplitude <= 0.15 rad) around a random posture, "
        "tracked from its first posture; 5 paths.\n"
    )
    print(
        "| arm | batch, perturbed seeds: µs/target, success | batch, random seeds: µs/target, "
        "success | trajectory: µs/point, success |"
    )
    print("|---|---|---|---|")
    rng = np.random.default_rng(1)
    for name, make in ARMS.items():
        arm = make()
        q_true = arm.sample(2000, random_state=rng)
        X = arm.fk(q_true)
        seeds = np.clip(q_true + rng.normal(scale=0.2, size=q_true.shape), *arm.limits.T)
        t_b = best_of(lambda arm=arm, X=X, seeds=seeds: solve_ik(arm, X, seeds), repeat)
        ok_b = solve_ik(arm, X, seeds).success.mean()
        rand = arm.sample(2000, random_state=rng)
        t_r = best_of(lambda arm=arm, X=X, rand=rand: solve_ik(arm, X, rand), max(1, repeat // 3))
        ok_r = solve_ik(arm, X, rand).success.mean()
        # A closed curve reachable by construction: the image of a small joint-space
        # ellipse around a posture in the middle 60 % of the limits.
        ok_t, t_t = [], []
        low, high = arm.limits[:, 0], arm.limits[:, 1]
        phase = np.linspace(0.0, 2 * pi, 200, endpoint=False)[:, None]
        for k in range(5):
            r = np.random.default_rng(100 + k)
            q_c = low + (high - low) * r.uniform(0.2, 0.8, arm.n_joints)
            amp = np.minimum(0.15, 0.2 * (high - low)) * r.uniform(0.5, 1.0, arm.n_joints)
            q_path = q_c + amp * np.cos(phase + r.uniform(0, 2 * pi, arm.n_joints))
            path = arm.fk(q_path)
            q0 = q_path[0]
            t_t.append(best_of(lambda arm=arm, path=path, q0=q0: solve_ik(arm, path, q0), repeat))
            ok_t.append(solve_ik(arm, path, q0).success.mean())
        print(
            f"| {name} | {t_b / 2000 * 1e6:.1f}, {ok_b:.1%} | {t_r / 2000 * 1e6:.1f}, "
            f"{ok_r:.1%} | {np.median(t_t) / 200 * 1e6:.1f}, {np.mean(ok_t):.1%} |"
        )

    print("\nworkspace_samples (Sec. IV-C arms, 0.4/0.4 -> 0.3/0.6 m, theta3 in [-pi/2, 0]):\n")
    ivc = ((-pi / 2, pi / 2), (0, pi / 2), (-pi / 2, 0))
    src, tgt = arm_3dof(0.4, 0.4, ivc), arm_3dof(0.3, 0.6, ivc)
    print("| shape | time (s) | success source | success target |")
    print("|---|---|---|---|")
    for shape in ("circle", "line"):
        ts, oks, okt = [], [], []
        for seed in range(5):
            t0 = time.perf_counter()
            w = workspace_samples(src, tgt, 200, shape, random_state=seed)
            ts.append(time.perf_counter() - t0)
            oks.append(w.success_source.mean())
            okt.append(w.success_target.mean())
        print(
            f"| {shape}, 200 points, 5 seeds | {np.median(ts):.2f} | {np.mean(oks):.1%} | "
            f"{np.mean(okt):.1%} |"
        )

    n_pairs = 200 if args.quick else 1000
    print(f"\nworkspace_pairs, n = {n_pairs} (median of 3 seeds):\n")
    print(
        "| source -> target | method | time (s) | candidates | unreachable | max |x_s - x_t| (m) |"
    )
    print("|---|---|---|---|---|---|")
    pairs = {
        "arm_3dof 0.4/0.4 -> 0.3/0.6": (arm_3dof(0.4, 0.4), arm_3dof(0.3, 0.6)),
        "ur10 -> ur5": (ur10(), ur5()),
        "panda -> ur5": (panda(), ur5()),
    }
    for name, (s, t) in pairs.items():
        for method in ("paths", "ik"):
            ts, cands, unre, gap = [], [], [], []
            for seed in range(3):
                t0 = time.perf_counter()
                w = workspace_pairs(s, t, n_pairs, random_state=seed, method=method)
                ts.append(time.perf_counter() - t0)
                cands.append(w.n_candidates)
                unre.append(w.n_unreachable)
                gap.append(np.abs(w.Z_source[:, s.n_joints :] - w.Z_target[:, t.n_joints :]).max())
            print(
                f"| {name} | {method} | {np.median(ts):.2f} | {int(np.median(cands))} | "
                f"{int(np.median(unre))} | {max(gap):.1e} |"
            )


if __name__ == "__main__":
    main()
