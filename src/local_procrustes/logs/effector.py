"""The end effector of a joint log, computed from its joint positions with a robot description.

The chain comes from :func:`~local_procrustes.robots.load_description` (a named
real arm) or :func:`~local_procrustes.robots.from_urdf`; its moving joints are
matched to the log's joints **by name** (read from the URDF along the path
from the base link to the tip link), never by position.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..robots import descriptions as _descriptions
from ..robots import from_urdf, load_description
from ._log import JointLog
from ._rotation import quat_from_matrix

__all__ = ["chain_joint_names", "with_fk_pose"]

_MOVING = ("revolute", "continuous", "prismatic")


def chain_joint_names(urdf, base_link: str, tip_link: str) -> tuple[list[str], list[str]]:
    """Names and types of the moving joints from `base_link` to `tip_link`, base first."""
    text = Path(urdf).read_bytes()
    try:
        root = ET.fromstring(text)
    except ET.ParseError as err:
        raise ValueError(f"{urdf} is not well-formed XML: {err}") from None
    by_child = {}
    for joint in root.iter("joint"):
        child, parent = joint.find("child"), joint.find("parent")
        if child is not None and parent is not None:
            by_child[child.get("link")] = joint
    names, types, link = [], [], tip_link
    while link != base_link:
        joint = by_child.get(link)
        if joint is None:
            raise ValueError(f"{urdf}: link {tip_link!r} is not below {base_link!r}")
        if joint.get("type") in _MOVING:
            names.append(joint.get("name"))
            types.append(joint.get("type"))
        link = joint.find("parent").get("link")
    return names[::-1], types[::-1]


def _named_robot(name: str):
    chain = load_description(name)  # raises on unknown names, listing the known ones
    urdf, base_link, tip_link = _descriptions.description_urdf(name)
    return chain, Path(urdf), base_link, tip_link


def with_fk_pose(
    log: JointLog,
    *,
    robot: str | None = None,
    urdf=None,
    base_link: str | None = None,
    tip_link: str | None = None,
) -> JointLog:
    """The log with ``pose`` from forward kinematics of its joint positions.

    Parameters
    ----------
    log : JointLog
        Positions in radians (metres for prismatic joints).
    robot : str, optional
        A name of :func:`~local_procrustes.robots.available_descriptions`.
    urdf : path-like, optional
        A URDF file, with `tip_link` (and `base_link`, default its root link).

    Raises
    ------
    ValueError
        If the log lacks a joint of the chain (the message lists both), or a
        position is outside the joint's limits.
    """
    if (robot is None) == (urdf is None):
        raise ValueError("give exactly one of robot= (--robot) and urdf= (--urdf with --tip)")
    if log.source.get("units") == "normalized":
        raise ValueError(
            "joint positions are normalised (-100..100): forward kinematics needs radians"
        )
    if robot is not None:
        chain, path, base_link, tip_link = _named_robot(robot)
    else:
        if not tip_link:
            raise ValueError("urdf= needs tip_link= (--tip): the link whose origin is the end")
        path = Path(urdf)
        if base_link is None:
            root = ET.parse(path).getroot()
            children = {j.find("child").get("link") for j in root.iter("joint")}
            roots = [lk.get("name") for lk in root.iter("link") if lk.get("name") not in children]
            base_link = roots[0]
        chain = from_urdf(str(path), base_link, tip_link)
    names, types = chain_joint_names(path, base_link, tip_link)
    missing = [n for n in names if n not in log.joint_names]
    if missing:
        raise ValueError(
            f"the log has no joint {', '.join(missing)} of {robot or path} (its chain's joints: "
            f"{', '.join(names)}); the log's joints are: {', '.join(log.joint_names)}"
        )
    # Continuous joints turn freely: a logged angle beyond +-pi is no error.
    limits = np.array(chain.limits, dtype=np.float64)
    for i, kind in enumerate(types):
        if kind == "continuous":
            limits[i] = (-1e9, 1e9)
    chain = chain.with_limits(limits)
    q = log.select(names).positions
    tol = 1e-9 * (1.0 + np.abs(limits))
    out = (q < limits[:, 0] - tol[:, 0]) | (q > limits[:, 1] + tol[:, 1])
    if out.any():
        row, j = (int(v[0]) for v in np.nonzero(out))
        raise ValueError(
            f"joint {names[j]} reaches {q[row, j]:.6g} at time {log.times[row]:.9g}, outside its "
            f"limits [{limits[j, 0]:.6g}, {limits[j, 1]:.6g}] in {robot or path} "
            f"({int(out[:, j].sum())} rows): wrong units, or another robot's joint?"
        )
    T = chain.fk_pose(q)
    pose = np.hstack([T[:, :3, 3], quat_from_matrix(T[:, :3, :3])])
    return replace(log, pose=pose, source={**log.source, "ee": f"fk:{robot or path}:{tip_link}"})
