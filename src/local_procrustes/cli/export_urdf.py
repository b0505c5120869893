"""``lpa export-urdf``: a calibrated chain mapping's target chain as a URDF file."""

from __future__ import annotations

import argparse

from ._common import INPUT_ERRORS, fail


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``export-urdf`` to the sub-commands `sub`."""
    cmd = sub.add_parser(
        "export-urdf",
        help="write the calibrated chain of a chain mapping as a URDF (ROS, MoveIt, Pinocchio)",
        description="Write the target's calibrated kinematic chain of a model fitted with a "
        "source chain (ChainMapping, or an AutoMapping that picked one) as a URDF file, with "
        "the joint and link names of the source's description.",
    )
    cmd.add_argument("model", help="a saved model (.npz) holding a calibrated chain")
    cmd.add_argument("-o", "--output", required=True, help="the URDF file to write")
    cmd.add_argument("--robot-name", default="calibrated", help="the <robot> name")
    return cmd


def run(args: argparse.Namespace) -> int:
    """Write the URDF; exit code 2 when the model holds no calibrated chain."""
    try:
        from ._common import load_mapping

        est = load_mapping(args.model)
        chain_model = getattr(est, "estimator_", est)  # an AutoMapping's pick
        if not hasattr(chain_model, "export_urdf"):
            raise ValueError(
                f"{args.model} holds a {type(chain_model).__name__}, which has no calibrated "
                "chain: fit it with a source chain (ChainMapping, 'chain' or 'chain_gp')."
            )
        path = chain_model.export_urdf(args.output, robot_name=args.robot_name)
    except INPUT_ERRORS as err:
        return fail("export-urdf", err)
    print(f"wrote {path} ({chain_model.n_joints_} joints)")
    return 0
