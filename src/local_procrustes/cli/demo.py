"""``lpa demo``: PA, LPA and the default mapping on the paper's 2-link arms and a real-arm pair."""

from __future__ import annotations

import argparse

from ._common import non_negative_int, positive_int


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``demo`` to the sub-commands `sub`."""
    demo = sub.add_parser(
        "demo", help="PA, LPA and the default mapping on the paper's arms and a real-arm pair"
    )
    demo.add_argument("--n-train", type=positive_int, default=200)
    demo.add_argument("--seed", type=non_negative_int, default=0)
    demo.add_argument(
        "--no-real", action="store_true", help="skip the UR5 -> UR10 pair (needs the descriptions)"
    )
    demo.add_argument(
        "--bags",
        metavar="DIR",
        help="write two ROS 2 MCAP bags to DIR instead (UR5 at 100 Hz, UR10 at 125 Hz, the same "
        "task at different speeds: the README's log example) and stop",
    )
    return demo


def _report(label: str, methods, Zs, Zt, Zs_test, Zt_test, n_joints: int) -> None:
    import numpy as np

    print(label)
    for name, est in methods:
        est.fit(Zs, Zt)
        err = np.asarray(est.predict(Zs_test)) - Zt_test
        rmse = float(np.sqrt(np.mean(np.sum(err[:, n_joints:] ** 2, axis=1))))
        extra = f" (K = {est.n_clusters_})" if hasattr(est, "n_clusters_") else ""
        extra = f" (picked {est.best_})" if hasattr(est, "best_") else extra
        print(f"  {name:28s} end-effector mapping RMSE: {rmse * 1000:10.4f} mm{extra}")


def run(args: argparse.Namespace) -> int:
    """The mapping RMSE of PA, LPA (the paper's) and the default on transferred points."""
    if args.bags:
        from ..logs import write_demo_bags
        from ._common import INPUT_ERRORS, fail

        try:
            paths = write_demo_bags(args.bags, overwrite=True)
        except INPUT_ERRORS as err:
            return fail("demo", err)
        print("wrote " + ", ".join(str(p) for p in paths.values()))
        return 0
    import numpy as np

    from ..datasets import paired_samples
    from ..mappings import make_mapping
    from ..robots import planar_2link

    source, target = planar_2link(0.3, 0.25), planar_2link(0.6, 0.2)
    Zs, Zt = paired_samples(source, target, args.n_train, random_state=args.seed)
    Zs_test, Zt_test = paired_samples(source, target, 10_000, random_state=args.seed + 1)
    paper_lpa = {"latent_dim": 3, "n_min": 7, "c_min": 1e-3}
    methods = [
        ("PA (Bocsi et al. 2013)", make_mapping("pa")),
        ("LPA (the paper's)", make_mapping("lpa", random_state=args.seed, **paper_lpa)),
        ("default (auto)", make_mapping("auto", random_state=args.seed)),
    ]
    _report(
        f"2-link arms 0.3/0.25 m -> 0.6/0.2 m (Sec. IV-A), {args.n_train} pairs, "
        "10 000 transferred points",
        methods,
        Zs,
        Zt,
        Zs_test,
        Zt_test,
        2,
    )
    if args.no_real:
        return 0
    from ..robots import load_description

    ur5, ur10 = load_description("ur5"), load_description("ur10")
    rng = np.random.default_rng(args.seed)
    q = rng.uniform(-np.pi / 2, np.pi / 2, size=(args.n_train + 10_000, 6))
    Zs_all, Zt_all = np.column_stack([q, ur5.fk(q)]), np.column_stack([q, ur10.fk(q)])
    n = args.n_train
    methods = [
        ("PA", make_mapping("pa")),
        ("LPA", make_mapping("lpa", random_state=args.seed)),
        ("default (auto)", make_mapping("auto", random_state=args.seed)),
    ]
    _report(
        f"UR5 -> UR10 (the same joint commands), {n} pairs, 10 000 transferred points",
        methods,
        Zs_all[:n],
        Zt_all[:n],
        Zs_all[n:],
        Zt_all[n:],
        6,
    )
    return 0
