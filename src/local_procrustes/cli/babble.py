"""``lpa babble``: learn a robot's inverse kinematics by goal babbling, optionally with transfer.

The robot is a built-in arm (``2link``, ``3link``: the target arms of Makondo & Rosman 2019;
``2link-source``, ``3link-source``: their sources; ``ur5``, ``ur10``, ``panda``, ``puma560``),
a robot description of example-robot-data (``xarm7``, ...) or a URDF (``--urdf F --base B
--tip L``). Goals are an evenly spaced grid of the robot's reachable workspace. With
``--source NAME --transfer-after N`` the source babbles the same number of samples first, and
after N target samples its data are mapped and seed the target's learner. The output is the
learnt inverse model (``lpa predict inverse.npz targets.csv -o joints.csv``); ``--state``
saves the whole babbling run, and a later call with the same ``--state`` resumes it.
"""

from __future__ import annotations

import argparse

from ._common import fail, finite_number, positive_int

_PLANAR2 = ((-1.5707963267948966, 0.0), (0.4, 2.9))
_PLANAR3 = (*_PLANAR2, (0.4, 2.9))


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``babble`` to the sub-commands `sub`."""
    p = sub.add_parser(
        "babble",
        help="learn an inverse model by goal babbling (optionally with transfer)",
        description="Learn a robot's inverse kinematics online by goal babbling and save it.",
    )
    p.add_argument("--robot", required=True, help="built-in arm, robot description, or a name")
    p.add_argument("--urdf", metavar="FILE", help="read the robot from this URDF")
    p.add_argument("--base", metavar="LINK", help="base link of --urdf (default: its root)")
    p.add_argument("--tip", metavar="LINK", help="tip link of --urdf")
    p.add_argument("--source", metavar="NAME", help="source robot to transfer from")
    p.add_argument("--transfer-after", type=positive_int, metavar="N", help="target samples")
    p.add_argument("--mapping", default="auto", choices=("auto", "lpa", "pa", "gp"))
    p.add_argument("--samples", type=positive_int, required=True, metavar="N")
    p.add_argument("--span", type=finite_number, metavar="RAD", help="joints within home +- RAD")
    p.add_argument("--spacing", type=finite_number, metavar="M", help="goal grid spacing (m)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--state", metavar="FILE", help="save the run here (resumed if it exists)")
    p.add_argument("-o", "--output", required=True, help="inverse model file (.npz)")
    return p


def _chain(name: str, args):
    import numpy as np

    from ..robots import arms, from_urdf, load_description, planar_2link, urdf_root_link
    from ..robots.chain import KinematicChain

    if args is not None and args.urdf:
        if not args.tip:
            raise ValueError("--urdf needs --tip LINK (and optionally --base LINK)")
        base = args.base or urdf_root_link(args.urdf)
        return from_urdf(args.urdf, base, args.tip), None
    builtins = {
        "2link": lambda: planar_2link(0.7, 0.4, limits=_PLANAR2),
        "2link-source": lambda: planar_2link(0.5, 0.5, limits=_PLANAR2),
        "3link": lambda: KinematicChain(
            [[a, 0, 0, 0] for a in (0.5, 0.25, 0.5)], limits=_PLANAR3, planar=True
        ),
        "3link-source": lambda: KinematicChain(
            [[a, 0, 0, 0] for a in (0.4, 0.3, 0.3)], limits=_PLANAR3, planar=True
        ),
    }
    key = name.lower()
    if key in builtins:
        chain = builtins[key]()
        return chain, chain.limits.mean(axis=1)
    if key in ("ur5", "ur10", "panda", "puma560"):
        return getattr(arms, key)(), np.array(arms.home_posture(key))
    return load_description(name), None


def run(args: argparse.Namespace) -> int:
    """Babble, transfer when asked, save the inverse model (and the run's state)."""
    from pathlib import Path

    import numpy as np

    from ..babbling import GoalBabbling, Robot, transfer_into, workspace_grid

    try:
        if (args.source is None) != (args.transfer_after is None):
            raise ValueError("--source and --transfer-after go together")
        chain, home = _chain(args.robot, args)
        if home is None:
            home = np.array(chain.limits).mean(axis=1)
        if args.span is not None:
            lim = np.array(chain.limits)
            lim = np.stack(
                [np.maximum(lim[:, 0], home - args.span), np.minimum(lim[:, 1], home + args.span)],
                1,
            )
            chain = chain.with_limits(lim)
        home = np.clip(home, chain.limits[:, 0], chain.limits[:, 1])
        robot = Robot.from_chain(chain, args.robot)
        spacing = args.spacing or (0.05 if chain.n_outputs == 2 else 0.1)
        goals = workspace_grid(robot, spacing, random_state=args.seed)
        radius = spacing
        # Paths of 25 steps between goals (Rolf et al.) and returns home of 10 on a 2-joint
        # arm, 3 and 5 on redundant and spatial arms (measured, experiments/babbling.py's
        # Config: Panda 0.934 with 3 / 5 against 0.872 with 5 / 10 steps at 10 000 samples).
        steps, home_steps = (25, 10) if chain.n_joints <= 2 else (3, 5)

        def babbler(goals, seed):
            return GoalBabbling(
                goals=goals,
                home=home,
                radius=radius,
                path_steps=steps,
                home_steps=home_steps,
                random_state=seed,
            )

        state = Path(args.state) if args.state else None
        if state is not None and state.is_file():
            gb = GoalBabbling.load(state)
        else:
            gb = babbler(goals, args.seed)
        if args.source is not None and not hasattr(gb, "n_samples_"):
            src_chain, _ = _chain(args.source, None)
            if src_chain.n_joints != chain.n_joints:
                raise ValueError(
                    f"--source {args.source} has {src_chain.n_joints} joints, the robot "
                    f"{chain.n_joints}: transfer into babbling replays the same commands"
                )
            src_chain = src_chain.with_limits(np.array(chain.limits))
            source = Robot.from_chain(src_chain, args.source)
            src_goals = workspace_grid(source, spacing, random_state=args.seed + 1)
            src = babbler(src_goals, args.seed + 1)
            src.run(source, args.samples)
            gb.run(robot, min(args.transfer_after, args.samples))
            info = transfer_into(gb, src, source, mapping=args.mapping, random_state=args.seed)
            print(f"lpa babble: transferred {info.n_kept} of {info.n_source} source samples")
        gb.run(robot, args.samples)
        gb.inverse_.save(args.output)
        if state is not None:
            gb.save(state)
    except (OSError, ValueError, TypeError, ImportError) as err:
        return fail("babble", err)
    print(
        f"lpa babble: {gb.n_samples_} samples, {gb.inverse_.n_models_} local maps -> {args.output}"
    )
    return 0
