"""Why unpaired pairing cannot reach 2x the oracle (BENCHMARKS.md, "Unpaired: identifiability").

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python bench/bench_unpaired_identifiability.py
    python bench/bench_unpaired_identifiability.py --setups twolink --sizes 1000 --seeds 0

Two unpaired logs are two independent clouds: their joint law depends on the two robots'
distributions of rows, never on which source row corresponds to which target row. On the
cases of ``lpa reproduce correspondence`` (``unpaired``: joint angles uniform over the same
box on both arms; the true partner of ``[θ, x_s(θ)]`` is ``[θ, x_t(θ)]``) every
re-parametrisation φ of the joint box that preserves the uniform law gives a second
correspondence ``θ -> φ(θ)`` that is just as consistent with the data: the clouds of both
worlds have the same law, so any method fed only the two clouds returns the same pairs
(in law) in both. Its mapping error in one of the two worlds is then at least half the
distance D between the two maps (triangle inequality), and the issue's goal (found / oracle
<= 2) cannot hold in both worlds once ``D > 2 (o1 + o2)``, the two worlds' oracle errors.

This script measures, per setup, size, noise and seed:

- ``oracle``: the best of PA / LPA / GP (the experiment's mappings) fitted on the oracle
  pairs (each source row with the target row nearest to its true image), on held-out
  joint-space pairs: the denominator of the goal;
- for swirls φ_ε of growing strength ε (the time-1 flow of a divergence-free field
  tangent to the box's faces, so it maps the box onto itself and keeps the uniform law;
  integrated with RK4, its Jacobian determinant is 1 to about 1e-8): ``D`` (the RMSE between
  the two maps on the held-out points, all target columns) and the mean joint displacement;
- per swirl: the oracle ``o2`` of the second world (the same fit on its own oracle pairs,
  scored on its own held-out images) and the first ε with ``D > 2 (o1 + o2)``: past it, found /
  oracle <= 2 in both worlds would need ``D <= 2 o1 + 2 o2``, so it fails in one of them; and
  the symmetric nearest-neighbour residual that ``pair_unpaired`` ranks its maps by, of the
  exact map of each world on the same two clouds (the truth does not score lower);
- 3-DoF: the exact mirror θ1 -> -θ1 (its limits are symmetric) as a second world, whose D
  needs no ε;
- what outside information buys: with the joint columns declared one shared signal (the
  experiment's own convention of the truth), ``pair_by_task_space`` on them (mutual nearest
  neighbours: ``tol`` the box's diagonal, ``ratio=1``) and the same mappings: found / oracle.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import cKDTree

from local_procrustes.correspondence import pair_by_task_space
from local_procrustes.experiments import correspondence as C

EPSILONS = (0.01, 0.02, 0.04, 0.08, 0.16, 0.32)


def swirl(u: np.ndarray, eps: float, axes=(0, 1), steps: int = 64) -> np.ndarray:
    """Time-1 flow of ``v = (∂ψ/∂b, -∂ψ/∂a)``, ``ψ = ε/π sin²(πa) sin²(πb)``, on [0, 1]².

    ``a, b`` are the normalised coordinates ``axes`` of `u` (the others are left alone).
    v is divergence-free and its normal component vanishes on the faces, so the flow maps
    the unit square onto itself and keeps the uniform law.
    """

    def field(p):
        a, b = p[:, 0], p[:, 1]
        return np.column_stack(
            [
                eps * np.sin(np.pi * a) ** 2 * np.sin(2 * np.pi * b),
                -eps * np.sin(2 * np.pi * a) * np.sin(np.pi * b) ** 2,
            ]
        )

    p = u[:, list(axes)].copy()
    h = 1.0 / steps
    for _ in range(steps):
        k1 = field(p)
        k2 = field(p + 0.5 * h * k1)
        k3 = field(p + 0.5 * h * k2)
        k4 = field(p + h * k3)
        p += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    out = u.copy()
    out[:, list(axes)] = p
    return out


def jacobian_determinant_error(eps: float, axes=(0, 1), n: int = 200, seed: int = 0) -> float:
    """Largest |det J - 1| of the swirl's flow, by central differences (a check of the flow)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.05, 0.95, size=(n, 2))
    h = 1e-5
    cols = []
    for k in range(2):
        step = np.zeros(2)
        step[k] = h
        cols.append((swirl(u + step, eps) - swirl(u - step, eps)) / (2 * h))
    det = cols[0][:, 0] * cols[1][:, 1] - cols[1][:, 0] * cols[0][:, 1]
    return float(np.max(np.abs(det - 1.0)))


class World:
    """A correspondence θ -> g(θ) between the arms' joint boxes, and the data it implies."""

    def __init__(self, source, target, g) -> None:
        self.source, self.target, self.g = source, target, g

    def images(self, theta: np.ndarray) -> np.ndarray:
        return C._rows(self.target, self.g(theta))


def best_rmse(setup, config, S, T, Ze_s, Ze_t, nj, seed) -> tuple[float, str]:
    scores = {}
    for name in config.mappings:
        est = C._mapping(name, setup, config, S.shape[0], seed).fit(S, T)
        scores[name] = C._score(est, Ze_s, Ze_t, nj)[0]
    name = min(scores, key=scores.get)
    return scores[name], name


def nn_residual(Y_std: np.ndarray, target_std: np.ndarray) -> float:
    """``pair_unpaired``'s ranking residual: mean squared distance both ways."""
    d_f, _ = cKDTree(target_std).query(Y_std)
    d_r, _ = cKDTree(Y_std).query(target_std)
    return float(np.mean(d_f**2) + np.mean(d_r**2))


def case(setup, n, noise, seed, config) -> list[dict]:
    source, target, _ = C._arms(setup)
    rng = np.random.default_rng(seed)
    low, high = source.limits[:, 0], source.limits[:, 1]
    # Swirl axes: 2-link both joints; 3-DoF the two pitch joints (θ1 has its own mirror).
    axes = (0, 1) if source.n_joints == 2 else (1, 2)

    def swirled(eps):
        return lambda q: low + (high - low) * swirl((q - low) / (high - low), eps, axes)

    theta = source.sample(n, rng)
    Ls = C._noisy(C._rows(source, theta), noise, rng)
    Lt = C._noisy(C._rows(target, target.sample(n, rng)), noise, rng)
    theta_eval = source.sample(config.n_eval, rng)
    Ze_s = C._rows(source, theta_eval)
    scale = Lt.std(axis=0)
    mean = Lt.mean(axis=0)
    tree = cKDTree(Lt / scale)
    target_std = (Lt - mean) / scale
    nj = target.n_joints

    def oracle_of(world):
        _, j = tree.query(world.images(theta) / scale)
        return best_rmse(setup, config, Ls, Lt[j], Ze_s, world.images(theta_eval), nj, seed)

    truth = World(source, target, lambda q: q)
    t0 = time.perf_counter()
    o1, o1_map = oracle_of(truth)
    base = {"setup": setup, "n": n, "noise": noise, "seed": seed, "oracle": o1}
    base["oracle_mapping"] = o1_map
    res_truth = nn_residual((truth.images(theta) - mean) / scale, target_std)
    alternatives = []
    if source.n_joints == 3 and np.isclose(low[0], -high[0]):
        mirror = np.array([-1.0, 1.0, 1.0])
        alternatives.append(("mirror θ1", None, World(source, target, lambda q: q * mirror)))
    alternatives += [
        (f"swirl {eps:g}", eps, World(source, target, swirled(eps))) for eps in EPSILONS
    ]
    rows = []
    for label, eps, world in alternatives:
        D = float(
            np.sqrt(np.mean(np.sum((truth.images(theta_eval) - world.images(theta_eval)) ** 2, 1)))
        )
        shift = float(np.mean(np.linalg.norm(world.g(theta_eval) - theta_eval, axis=1)))
        o2, o2_map = oracle_of(world)
        rows.append(
            {
                **base,
                "world": label,
                "D": D,
                "joint_shift": shift,
                "oracle_2": o2,
                "oracle_2_mapping": o2_map,
                # > 1: the goal fails in one of the two worlds, whatever the method.
                "bound": D / (2 * (o1 + o2)),
                "residual_truth": res_truth,
                "residual_world": nn_residual((world.images(theta) - mean) / scale, target_std),
            }
        )
        if eps is not None and rows[-1]["bound"] > 1:
            break
    # A tolerance no pair exceeds (the joint box's diagonal): mutual nearest neighbours.
    reach = float(np.linalg.norm(np.ptp(np.vstack([Ls[:, :nj], Lt[:, :nj]]), axis=0)))
    shared = pair_by_task_space(Ls[:, :nj], Lt[:, :nj], reach, ratio=1.0)
    S, T = shared.take(Ls, Lt)
    joint_rmse, _ = best_rmse(setup, config, S, T, Ze_s, truth.images(theta_eval), nj, seed)
    for row in rows:
        row["seconds"] = time.perf_counter() - t0
        row["joint_pairs"] = len(shared)
        row["joint_columns_ratio"] = joint_rmse / o1
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--setups", default="twolink,threedof")
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--noises", default="0,0.001")
    ap.add_argument("--seeds", default="0,1,2")
    args = ap.parse_args()
    config = C.Config()
    print(f"swirl check: max |det J - 1| at ε = 0.32: {jacobian_determinant_error(0.32):.1e}")
    print()
    print(
        "| setup | N | noise | seed | oracle (mapping) | first swirl with D > 2 (o1 + o2) | "
        "mean joint shift (rad) | D | D / 2 (o1 + o2) | oracle o2 of that world | "
        "residual: truth / that world | mirror θ1: D / 2 (o1 + o2), residuals | "
        "joint columns shared: pairs, found / oracle | s |"
    )
    print("|---|---:|---:|---:|---|---|---:|---:|---:|---:|---|---|---|---:|")
    for setup in args.setups.split(","):
        for n in (int(s) for s in args.sizes.split(",")):
            for noise in (float(s) for s in args.noises.split(",")):
                for seed in (int(s) for s in args.seeds.split(",")):
                    rows = case(setup, n, noise, seed, config)
                    hit = next(
                        (r for r in rows if r["bound"] > 1 and r["world"] != "mirror θ1"), None
                    )
                    mir = next((r for r in rows if r["world"] == "mirror θ1"), None)
                    o = rows[0]
                    cells = [
                        setup,
                        str(n),
                        f"{noise:g}",
                        str(seed),
                        f"{o['oracle']:.4g} ({o['oracle_mapping']})",
                    ]
                    if hit:
                        cells += [
                            hit["world"],
                            f"{hit['joint_shift']:.3f}",
                            f"{hit['D']:.4g}",
                            f"{hit['bound']:.2f}",
                            f"{hit['oracle_2']:.4g} ({hit['oracle_2_mapping']})",
                            f"{hit['residual_truth']:.4f} / {hit['residual_world']:.4f}",
                        ]
                    else:
                        cells += ["none up to ε = 0.32", "", "", "", "", ""]
                    if mir:
                        cells.append(
                            f"{mir['bound']:.1f}, {mir['residual_truth']:.4f} / "
                            f"{mir['residual_world']:.4f}"
                        )
                    else:
                        cells.append("")
                    cells.append(f"{o['joint_pairs']}, {o['joint_columns_ratio']:.2f}")
                    cells.append(f"{o['seconds']:.0f}")
                    print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
