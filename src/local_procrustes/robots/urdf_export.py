"""A kinematic chain as a URDF file, with the joint names of the description it came from.

:func:`export_urdf` writes a :class:`~local_procrustes.robots.KinematicChain`
(a calibrated one: :attr:`ChainMapping.calibrated_chain_
<local_procrustes.mappings.ChainMapping>`) as a URDF for ROS, MoveIt or
Pinocchio: one joint a chain joint, its origin the chain's constant transform
``F_{i-1}`` and its axis the z axis of the joint frame, and a fixed joint to the
tip link (``F_n``), so the file's forward kinematics is the chain's (checked
with Pinocchio to 1e-9 m in the tests). :func:`chain_joint_names` reads the
names of the moving joints (and their child links) along a description's chain,
so that the exported file can be dropped in where the source's was.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import NamedTuple
from xml.sax.saxutils import quoteattr

import numpy as np
from scipy.spatial.transform import Rotation

from .._serialization import atomic_write_bytes
from .chain import KinematicChain
from .descriptions import description_urdf

__all__ = ["ChainNames", "chain_joint_names", "export_urdf", "urdf_text"]


class ChainNames(NamedTuple):
    """The names along a description's chain (:func:`chain_joint_names`).

    ``joints`` and ``links`` (each moving joint's child link) have one entry a
    joint of the chain; ``base_link`` and ``tip_link`` end it.
    """

    joints: tuple[str, ...]
    links: tuple[str, ...]
    base_link: str
    tip_link: str


def _description_entry(name: str) -> tuple[str, str, str]:
    """(URDF path, base link, tip link) of a named description of :func:`load_description`."""
    return description_urdf(name)


def chain_joint_names(
    source: str | os.PathLike, base_link: str | None = None, tip_link: str | None = None
) -> ChainNames:
    """The moving joints' (and their child links') names from `base_link` to `tip_link`.

    Parameters
    ----------
    source : str or path-like
        A :func:`~local_procrustes.robots.load_description` name, or a URDF file.
    base_link, tip_link : str, optional
        The chain's ends; for a description name by default its table's
        links, for a URDF file both are required.

    Returns
    -------
    ChainNames
    """
    path = os.fspath(source)
    if not os.path.isfile(path):
        path, default_base, default_tip = _description_entry(str(source))
        base_link = default_base if base_link is None else base_link
        tip_link = default_tip if tip_link is None else tip_link
    if base_link is None or tip_link is None:
        raise ValueError(
            f"a URDF file needs base_link and tip_link; got {base_link!r}, {tip_link!r}."
        )
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    root = etree.parse(path, parser).getroot()
    by_child = {j.find("child").get("link"): j for j in root.findall("joint")}
    joints, links, link = [], [], tip_link
    while link != base_link:
        if link not in by_child:
            raise ValueError(
                f"tip_link {tip_link!r} is not below base_link {base_link!r} in {path}."
            )
        joint = by_child[link]
        if joint.get("type") != "fixed":
            joints.append(joint.get("name"))
            links.append(link)
        link = joint.find("parent").get("link")
    return ChainNames(tuple(reversed(joints)), tuple(reversed(links)), base_link, tip_link)


def _origin(T: np.ndarray) -> str:
    """``<origin>`` of a transform: URDF's rpy is ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    with warnings.catch_warnings():
        # At pitch ±pi/2 (a joint frame turned onto z) scipy sets yaw to 0 and says so.
        warnings.simplefilter("ignore", UserWarning)
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    xyz = " ".join(repr(float(v)) for v in T[:3, 3])
    return f'<origin xyz="{xyz}" rpy="{" ".join(repr(float(v)) for v in rpy)}"/>'


def urdf_text(
    chain: KinematicChain,
    joint_names=None,
    *,
    link_names=None,
    base_link: str = "base_link",
    tip_link: str = "tip",
    robot_name: str = "calibrated",
    effort: float = 0.0,
    velocity: float = 0.0,
) -> str:
    """The URDF of `chain`: one joint a chain joint (axis z of its frame), a fixed tip joint.

    Joint ``i``'s origin is the chain's constant transform ``F_{i-1}``, and the
    tip link hangs off the last link by ``F_n``, so the description's forward
    kinematics is the chain's. See :func:`export_urdf`.
    """
    if not isinstance(chain, KinematicChain):
        raise TypeError(f"chain must be a KinematicChain; got {type(chain).__name__}.")
    n = chain.n_joints
    joint_names = [f"joint_{i + 1}" for i in range(n)] if joint_names is None else joint_names
    link_names = [f"link_{i + 1}" for i in range(n)] if link_names is None else link_names
    for what, names in (("joint_names", joint_names), ("link_names", link_names)):
        if isinstance(names, str) or len(names) != n:
            raise ValueError(f"{what} must hold one name a joint ({n}); got {names!r}.")
    all_links = [base_link, *link_names, tip_link]
    if len(set(all_links)) != len(all_links) or len(set(joint_names)) != n:
        raise ValueError(f"link and joint names must be unique; got {all_links}, {joint_names}.")
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(str(robot_name))}>"]
    lines += [f"  <link name={quoteattr(str(link))}/>" for link in all_links]
    F = chain.transforms
    for i in range(n):
        kind = "revolute" if chain.revolute[i] else "prismatic"
        low, high = chain.limits[i]
        lines += [
            f"  <joint name={quoteattr(str(joint_names[i]))} type={quoteattr(kind)}>",
            f"    <parent link={quoteattr(str(all_links[i]))}/>",
            f"    <child link={quoteattr(str(all_links[i + 1]))}/>",
            f"    {_origin(F[i])}",
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{float(low)!r}" upper="{float(high)!r}" '
            f'effort="{float(effort)!r}" velocity="{float(velocity)!r}"/>',
            "  </joint>",
        ]
    lines += [
        f'  <joint name={quoteattr(str(tip_link) + "_joint")} type="fixed">',
        f"    <parent link={quoteattr(str(all_links[n]))}/>",
        f"    <child link={quoteattr(str(tip_link))}/>",
        f"    {_origin(F[n])}",
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(lines)


def export_urdf(
    chain: KinematicChain,
    path: str | os.PathLike,
    joint_names=None,
    *,
    link_names=None,
    base_link: str = "base_link",
    tip_link: str = "tip",
    robot_name: str = "calibrated",
    effort: float = 0.0,
    velocity: float = 0.0,
) -> Path:
    """Write `chain` as a URDF file (for ROS, MoveIt, Pinocchio), atomically.

    Parameters
    ----------
    chain : KinematicChain
        E.g. :attr:`~local_procrustes.robots.Calibration.chain`, or a calibrated
        mapping's ``calibrated_chain_``.
    path : str or path-like
    joint_names, link_names : sequence of str, optional
        One a joint (a link: each joint's child); e.g. the source description's,
        :func:`chain_joint_names`. Default ``joint_1 …``, ``link_1 …``.
    base_link, tip_link : str
        Names of the base link and of the tip link (the end effector's frame).
    robot_name : str
    effort, velocity : float, default=0
        The ``<limit>`` attributes URDF requires; kinematics does not use them.

    Returns
    -------
    Path
        The file written.
    """
    text = urdf_text(
        chain, joint_names, link_names=link_names, base_link=base_link, tip_link=tip_link,
        robot_name=robot_name, effort=effort, velocity=velocity,
    )  # fmt: skip
    atomic_write_bytes(path, lambda handle: handle.write(text.encode("utf-8")))
    return Path(path)
