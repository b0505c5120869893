"""Named arms: the paper's simulated arms (Sec. IV) and well-known real arms.

Every constructor returns a :class:`KinematicChain` whose end effector is a
position (the paper's ``x``); ``tool`` adds an optional constant offset.
:func:`home_posture` gives the real arms' working ("home"/"ready") postures.
"""

from __future__ import annotations

from math import pi

import numpy as np

from .._validation import check_real
from .chain import KinematicChain, _as_transform

__all__ = ["arm_3dof", "home_posture", "panda", "planar_2link", "puma560", "ur5", "ur10"]

_DEG = pi / 180.0

# Joint angles (rad) of each real arm's working posture; see home_posture for the sources.
_UR_HOME = (0.0, -pi / 2, pi / 2, -pi / 2, -pi / 2, 0.0)
_HOME = {
    "puma560": (0.0, pi / 2, -pi / 2, 0.0, 0.0, 0.0),
    "ur5": _UR_HOME,
    "ur10": _UR_HOME,
    "panda": (0.0, -pi / 4, 0.0, -3 * pi / 4, 0.0, pi / 2, pi / 4),
}


def home_posture(name: str) -> np.ndarray:
    """The working posture of a real arm, a fresh (n_joints,) array in radians.

    * ``"puma560"``: ``(0, π/2, -π/2, 0, 0, 0)``, the "ready" posture ``qr`` of
      Robotics Toolbox for Python's ``Puma560`` (arm straight up).
    * ``"ur5"``, ``"ur10"``: ``(0, -π/2, π/2, -π/2, -π/2, 0)``, elbow up with the
      flange pointing down, in front of the base (UR's own zero posture is the
      arm stretched out horizontally, on the edge of its workspace).
    * ``"panda"``: ``(0, -π/4, 0, -3π/4, 0, π/2, π/4)``, the start posture of
      libfranka's example programs (the flange above the table, pointing down).

    Parameters
    ----------
    name : {"puma560", "ur5", "ur10", "panda"}

    Returns
    -------
    ndarray of shape (n_joints,)
    """
    if name not in _HOME:
        raise ValueError(f"no home posture for {name!r}; known arms: {', '.join(sorted(_HOME))}.")
    return np.array(_HOME[name], dtype=np.float64)


def _check_links(**links: float) -> None:
    for name, value in links.items():
        check_real(value, name)
        if value <= 0:
            raise ValueError(f"link length {name} must be positive (metres); got {value!r}.")


def planar_2link(
    l1: float,
    l2: float,
    limits=((0.0, pi / 2), (0.0, pi)),
    *,
    out_of_limits: str = "raise",
) -> KinematicChain:
    """The planar 2-link arm of Sec. IV-A.

    ``x = l1 cos θ1 + l2 cos(θ1 + θ2)``, ``y = l1 sin θ1 + l2 sin(θ1 + θ2)``;
    ``fk`` returns ``(x, y)`` (a ``planar=True`` chain).

    Parameters
    ----------
    l1, l2 : float
        Link lengths in metres (> 0). The paper's experiment 1 uses 0.3/0.25 m
        (source) and 0.6/0.2 m (target).
    limits : array-like of shape (2, 2), default=((0, pi/2), (0, pi))
        The paper's joint ranges.
    out_of_limits : {"raise", "clip"}, default="raise"
    """
    _check_links(l1=l1, l2=l2)
    return KinematicChain(
        [[l1, 0.0, 0.0, 0.0], [l2, 0.0, 0.0, 0.0]],
        limits=limits,
        planar=True,
        out_of_limits=out_of_limits,
    )


def arm_3dof(
    l1: float,
    l2: float,
    limits=((-pi / 2, pi / 2), (0.0, pi / 2), (0.0, pi / 2)),
    *,
    out_of_limits: str = "raise",
) -> KinematicChain:
    """The 3-DoF arm of Sec. IV-B/C: a base yaw about z, then two pitch joints.

    The pitch joints move links ``l1`` and ``l2`` in the vertical plane at
    azimuth ``θ1``::

        r = l1 cos θ2 + l2 cos(θ2 + θ3)
        x = r cos θ1,  y = r sin θ1,  z = l1 sin θ2 + l2 sin(θ2 + θ3)

    Parameters
    ----------
    l1, l2 : float
        Link lengths in metres (> 0).
    limits : array-like of shape (3, 2)
        Default: Sec. IV-B, ``θ1 ∈ [-π/2, π/2]``, ``θ2, θ3 ∈ [0, π/2]``. Sec.
        IV-C uses ``θ3 ∈ [-π/2, 0]``:
        ``limits=((-pi/2, pi/2), (0, pi/2), (-pi/2, 0))``.
    out_of_limits : {"raise", "clip"}, default="raise"
    """
    _check_links(l1=l1, l2=l2)
    return KinematicChain(
        [[0.0, pi / 2, 0.0, 0.0], [l1, 0.0, 0.0, 0.0], [l2, 0.0, 0.0, 0.0]],
        limits=limits,
        out_of_limits=out_of_limits,
    )


def puma560(*, tool=None, base=None, out_of_limits: str = "raise") -> KinematicChain:
    """Unimation Puma 560, standard DH, position of the wrist flange (plus ``tool``).

    Source: P. Corke, Robotics Toolbox for Python (``roboticstoolbox.models.DH.Puma560``,
    after Corke & Armstrong-Hélouvry 1994 and Armstrong, Khatib & Burdick 1986):

    ===  ======  =======  =======  ===============
    j    a (m)   α        d (m)    limits (deg)
    ===  ======  =======  =======  ===============
    1    0       +90°     0.67183  [-160, 160]
    2    0.4318  0        0        [-45, 225]
    3    0.0203  -90°     0.15005  [-225, 45]
    4    0       +90°     0.4318   [-110, 170]
    5    0       -90°     0        [-100, 100]
    6    0       0        0        [-266, 266]
    ===  ======  =======  =======  ===============

    ``d1 = 26.45 in`` is the height of the shoulder axis above the mounting
    surface. At ``q = 0`` the flange is at ``(0.4521, -0.15005, 1.10363)``.
    """
    inch = 0.0254
    dh = [
        [0.0, pi / 2, 26.45 * inch, 0.0],
        [0.4318, 0.0, 0.0, 0.0],
        [0.0203, -pi / 2, 0.15005, 0.0],
        [0.0, pi / 2, 0.4318, 0.0],
        [0.0, -pi / 2, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0],
    ]
    limits = (
        np.array([[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]])
        * _DEG
    )
    return KinematicChain(dh, limits=limits, tool=tool, base=base, out_of_limits=out_of_limits)


def _ur(d1, a2, a3, d4, d5, d6, tool, base, out_of_limits) -> KinematicChain:
    dh = [
        [0.0, pi / 2, d1, 0.0],
        [a2, 0.0, 0.0, 0.0],
        [a3, 0.0, 0.0, 0.0],
        [0.0, pi / 2, d4, 0.0],
        [0.0, -pi / 2, d5, 0.0],
        [0.0, 0.0, d6, 0.0],
    ]
    limits = np.tile([-2 * pi, 2 * pi], (6, 1))
    return KinematicChain(dh, limits=limits, tool=tool, base=base, out_of_limits=out_of_limits)


def ur5(*, tool=None, base=None, out_of_limits: str = "raise") -> KinematicChain:
    """Universal Robots UR5 (CB-series), standard DH, position of the tool flange.

    Source: Universal Robots, "DH parameters for calculations of kinematics and
    dynamics" (universal-robots.com support article): ``d1 = 0.089159``,
    ``a2 = -0.425``, ``a3 = -0.39225``, ``d4 = 0.10915``, ``d5 = 0.09465``,
    ``d6 = 0.0823`` m; ``α = (π/2, 0, 0, π/2, -π/2, 0)``. Every joint has the
    published range ±360°. (Robotics Toolbox for Python's ``UR5`` model has
    ``d1 = 0.089459``; the vendor's figure is used here.)

    At ``q = 0`` the flange is at ``(a2 + a3, -(d4 + d6), d1 - d5) =
    (-0.81725, -0.19145, -0.005491)`` in the base frame of the DH model.
    """
    return _ur(0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823, tool, base, out_of_limits)


def ur10(*, tool=None, base=None, out_of_limits: str = "raise") -> KinematicChain:
    """Universal Robots UR10 (CB-series), standard DH, position of the tool flange.

    Source: Universal Robots, "DH parameters for calculations of kinematics and
    dynamics": ``d1 = 0.1273``, ``a2 = -0.612``, ``a3 = -0.5723``,
    ``d4 = 0.163941``, ``d5 = 0.1157``, ``d6 = 0.0922`` m; ``α`` as for the UR5;
    every joint ±360°.

    At ``q = 0`` the flange is at ``(-1.1843, -0.256141, 0.0116)``.
    """
    return _ur(0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922, tool, base, out_of_limits)


def panda(*, tool=None, base=None, out_of_limits: str = "raise") -> KinematicChain:
    """Franka Emika Panda, modified (Craig) DH, position of the flange (plus ``tool``).

    Source: Franka Control Interface documentation, "Robot and interface
    specifications" (frankaemika.github.io/docs/control_parameters.html), rows
    ``(a_{i-1}, d_i, α_{i-1})``:

    ======  =======  ======  =====  =====================
    joint   a (m)    d (m)   α      limits (rad)
    ======  =======  ======  =====  =====================
    1       0        0.333   0      [-2.8973, 2.8973]
    2       0        0       -π/2   [-1.7628, 1.7628]
    3       0        0.316   π/2    [-2.8973, 2.8973]
    4       0.0825   0       π/2    [-3.0718, -0.0698]
    5       -0.0825  0.384   -π/2   [-2.8973, 2.8973]
    6       0        0       π/2    [-0.0175, 3.7525]
    7       0.088    0       π/2    [-2.8973, 2.8973]
    flange  0        0.107   0      —
    ======  =======  ======  =====  =====================

    The flange row is folded into the tool transform (a translation of 0.107 m
    along the last z axis), so ``tool`` is applied after the flange. (The
    Franka Hand adds ``tool=(0, 0, 0.1034)``.) At ``q = 0`` the flange is at
    ``(0.088, 0, 0.926)``.
    """
    dh = [
        [0.0, 0.0, 0.333, 0.0],
        [0.0, -pi / 2, 0.0, 0.0],
        [0.0, pi / 2, 0.316, 0.0],
        [0.0825, pi / 2, 0.0, 0.0],
        [-0.0825, -pi / 2, 0.384, 0.0],
        [0.0, pi / 2, 0.0, 0.0],
        [0.088, pi / 2, 0.0, 0.0],
    ]
    limits = [
        [-2.8973, 2.8973],
        [-1.7628, 1.7628],
        [-2.8973, 2.8973],
        [-3.0718, -0.0698],
        [-2.8973, 2.8973],
        [-0.0175, 3.7525],
        [-2.8973, 2.8973],
    ]
    flange = np.eye(4)
    flange[2, 3] = 0.107
    total_tool = flange @ _as_transform(tool, "tool")
    return KinematicChain(
        dh,
        limits=limits,
        tool=total_tool,
        base=base,
        convention="modified",
        out_of_limits=out_of_limits,
    )
