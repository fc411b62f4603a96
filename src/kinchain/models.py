"""The model zoo: the lecture's toy arm and classic manipulators as `SerialRobot`s.

Every function returns a new robot with joint limits and named configurations
(``robot.configs["home"]`` always exists). Each docstring cites where its DH
table, limits and configurations come from and says what the last frame is.
Speed limits (``robot.vlim``, ``alim``, ``jlim``) are the makers' published
figures where there are any (Panda: all three; UR5, UR10, iiwa14: joint
speeds) and inf otherwise.
`names` lists the models; ``getattr(kinchain.models, name)()`` builds one.

Examples
--------
>>> from kinchain import models
>>> "lecture_arm" in models.names()
True
>>> arm = models.lecture_arm()
>>> arm.fk(arm.configs["shown"])[:3, 3].round(6) + 0.0
array([-230.,   28.,  260.])
"""

from __future__ import annotations

import math

import numpy as np

from . import se3
from ._checks import as_float_array
from .robot.link import Link
from .robot.serial import SerialRobot

__all__ = ["names", "lecture_arm", "puma560", "stanford", "ur5", "ur10", "panda", "iiwa14", "planar", "scara"]

_DEG = math.pi / 180.0


def names() -> tuple[str, ...]:
    """Names of the model functions in this module, in zoo order.

    Returns
    -------
    tuple of str
        Each name is a function of `kinchain.models` that returns a
        `SerialRobot` when called without arguments (``planar`` optionally
        takes the number of joints and the link lengths).

    Examples
    --------
    >>> names()[0]
    'lecture_arm'
    """
    return tuple(n for n in __all__ if n != "names")


def lecture_arm() -> SerialRobot:
    """The lecture's 4-joint toy arm ("Spielzeugarm"), standard DH, lengths in mm.

    DH table from the lecture *Grundlagen der Robotik*, section "Beispiel:
    Bestimmung der Transformationsmatrix T6" (``a = 20, 160, 0, 0`` mm,
    ``alpha = -90, 0, +90, 0`` deg, ``d = 100, 0, 28, 250`` mm, all joints
    revolute, no offsets). The last frame is KS4, the frame of link 4 (no
    tool): the lecture's ``T6 = A1 A2 A3 A4``.

    Configurations: ``"home"`` = all zeros; ``"shown"`` = (0, -90 deg, 0, 0),
    the pose pictured on the slide. The lecture gives no joint limits; the
    limits here (+-180 deg for every joint) are kinchain's choice, wide
    enough for every pose the lecture evaluates.

    Returns
    -------
    SerialRobot
        ``name="lecture_arm"``, ``unit="mm"``.

    Examples
    --------
    >>> arm = lecture_arm()
    >>> arm.fk([0, 0, 0, 0])[:3, 3]
    array([180.,  28., 350.])
    """
    lim = (-math.pi, math.pi)
    links = [
        Link(a=20.0, alpha=-90 * _DEG, d=100.0, qlim=lim),
        Link(a=160.0, alpha=0.0, d=0.0, qlim=lim),
        Link(a=0.0, alpha=90 * _DEG, d=28.0, qlim=lim),
        Link(a=0.0, alpha=0.0, d=250.0, qlim=lim),
    ]
    configs = {"home": np.zeros(4), "shown": np.array([0.0, -90 * _DEG, 0.0, 0.0])}
    return SerialRobot(links, convention="standard", name="lecture_arm", unit="mm", configs=configs)


def puma560() -> SerialRobot:
    """Unimation Puma 560, standard DH, lengths in m.

    Kinematics and joint limits as in P. Corke, *Robotics, Vision and Control*
    (Springer), and the Robotics Toolbox's ``mdl_puma560``, which takes them
    from P. Corke and B. Armstrong-Helouvry, "A search for consensus among
    model parameters reported for the PUMA 560 robot", ICRA 1994 (limits
    after Wang & Chen, IEEE Trans. RA 7(4), 1991). Frame 0 is at the
    shoulder (``d1 = 0``: the mounting height is not included). The last
    frame is frame 6, the wrist centre's frame with z along the flange axis
    (no tool).

    Configurations: ``"home"`` and ``"qz"`` = zeros (the L shape),
    ``"ready"`` = (0, 90, -90, 0, 0, 0) deg (arm straight up), ``"stretch"`` =
    (0, 0, -90, 0, 0, 0) deg (arm stretched along x), ``"nominal"`` = (0, 45,
    -180, 0, 45, 0) deg (a non-singular pose; the book's qn with q3 = -180 deg
    so that it lies within the limits).

    Examples
    --------
    >>> puma560().fk(np.zeros(6))[:3, 3].round(5)
    array([ 0.4521 , -0.15005,  0.4318 ])
    """
    deg = _DEG
    rows = [  # (a, alpha, d, qlim in deg)
        (0.0, 90 * deg, 0.0, (-160, 160)),
        (0.4318, 0.0, 0.0, (-45, 225)),
        (0.0203, -90 * deg, 0.15005, (-225, 45)),
        (0.0, 90 * deg, 0.4318, (-110, 170)),
        (0.0, -90 * deg, 0.0, (-100, 100)),
        (0.0, 0.0, 0.0, (-266, 266)),
    ]
    links = [Link(a=a, alpha=al, d=d, qlim=(lo * deg, hi * deg)) for a, al, d, (lo, hi) in rows]
    zeros = np.zeros(6)
    configs = {"home": zeros, "qz": zeros,
               "ready": np.deg2rad([0, 90, -90, 0, 0, 0]),
               "stretch": np.deg2rad([0, 0, -90, 0, 0, 0]),
               "nominal": np.deg2rad([0, 45, -180, 0, 45, 0])}
    return SerialRobot(links, convention="standard", name="puma560", unit="m", configs=configs)


def stanford() -> SerialRobot:
    """The Stanford (Scheinman) arm, standard DH, lengths in m; joint 3 is prismatic.

    Kinematics as in P. Corke, *Robotics, Vision and Control*, and the
    Robotics Toolbox's ``mdl_stanford`` (from Stanford AIM-177, figure 2.3):
    ``d1 = 0.412``, ``d2 = 0.154``, joint 3 slides along z with ``theta3 =
    -90 deg``, ``d6 = 0.263``. Limits as there: +-170 deg for joints 1, 2, 4,
    6, +-90 deg for joint 5 (Dobrotin & Scheinman, IJCAI 1973) and a stroke of
    0.3048..1.27 m for joint 3 (Corke's estimate). The last frame is frame 6
    at the flange (no tool).

    Configurations: ``"home"`` = zeros except joint 3 at its shortest stroke
    (0.3048 m), since q3 = 0 lies outside the stroke; ``"mid"`` has joint 3
    half extended and the wrist bent by 45 deg.

    Examples
    --------
    >>> stanford().revolute
    array([ True,  True, False,  True,  True,  True])
    """
    deg = _DEG
    r170 = (-170 * deg, 170 * deg)
    links = [
        Link(alpha=-90 * deg, d=0.412, qlim=r170),
        Link(alpha=90 * deg, d=0.154, qlim=r170),
        Link(theta=-90 * deg, joint="prismatic", qlim=(12 * 0.0254, 50 * 0.0254)),
        Link(alpha=-90 * deg, qlim=r170),
        Link(alpha=90 * deg, qlim=(-90 * deg, 90 * deg)),
        Link(d=0.263, qlim=r170),
    ]
    configs = {"home": np.array([0.0, 0.0, 12 * 0.0254, 0.0, 0.0, 0.0]),
               "mid": np.array([0.0, 0.0, 31 * 0.0254, 0.0, 45 * deg, 0.0])}
    return SerialRobot(links, convention="standard", name="stanford", unit="m", configs=configs)


def _ur(name: str, d1: float, a2: float, a3: float, d4: float, d5: float, d6: float,
        vlim_deg: tuple) -> SerialRobot:
    deg = _DEG
    lim = (-2 * math.pi, 2 * math.pi)
    rows = [(0.0, 90 * deg, d1), (a2, 0.0, 0.0), (a3, 0.0, 0.0),
            (0.0, 90 * deg, d4), (0.0, -90 * deg, d5), (0.0, 0.0, d6)]
    links = [Link(a=a, alpha=al, d=d, qlim=lim) for a, al, d in rows]
    configs = {"home": np.zeros(6), "upright": np.deg2rad([0, -90, 0, -90, 0, 0])}
    return SerialRobot(links, convention="standard", name=name, unit="m", configs=configs,
                       vlim=np.deg2rad(vlim_deg))


def ur5() -> SerialRobot:
    """Universal Robots UR5 (CB3), standard DH, lengths in m.

    DH parameters as published by Universal Robots ("Parameters for
    calculations of kinematics and dynamics", support article; UR5 CB3):
    ``d1 = 0.089159``, ``a2 = -0.425``, ``a3 = -0.39225``, ``d4 = 0.10915``,
    ``d5 = 0.09465``, ``d6 = 0.0823``, ``alpha = (90, 0, 0, 90, -90, 0) deg``.
    Limits: +-360 deg on every joint (UR's joint range); joint speed 180 deg/s
    on every joint (``vlim``, UR5 CB3 technical specifications). UR publishes
    no joint acceleration or jerk limit: ``alim``, ``jlim`` are inf. The last
    frame is the tool flange frame (frame 6, no tool).

    Configurations: ``"home"`` = zeros (arm stretched horizontally);
    ``"upright"`` = (0, -90, 0, -90, 0, 0) deg, the vertical pose.

    Examples
    --------
    >>> ur5().fk(np.zeros(6))[:3, 3].round(5)
    array([-0.81725, -0.19145, -0.00549])
    """
    return _ur("ur5", 0.089159, -0.425, -0.39225, 0.10915, 0.09465, 0.0823, (180,) * 6)


def ur10() -> SerialRobot:
    """Universal Robots UR10 (CB3), standard DH, lengths in m.

    DH parameters as published by Universal Robots ("Parameters for
    calculations of kinematics and dynamics", support article; UR10 CB3):
    ``d1 = 0.1273``, ``a2 = -0.612``, ``a3 = -0.5723``, ``d4 = 0.163941``,
    ``d5 = 0.1157``, ``d6 = 0.0922``, ``alpha = (90, 0, 0, 90, -90, 0) deg``.
    Limits: +-360 deg on every joint; joint speeds 120 deg/s (base, shoulder)
    and 180 deg/s (elbow, wrists) (``vlim``, UR10 CB3 technical
    specifications); no published acceleration or jerk limit (inf). The last
    frame is the tool flange frame (frame 6, no tool).

    Configurations: ``"home"`` = zeros; ``"upright"`` = (0, -90, 0, -90, 0, 0) deg.

    Examples
    --------
    >>> ur10().fk(np.zeros(6))[:3, 3].round(4)
    array([-1.1843, -0.2561,  0.0116])
    """
    return _ur("ur10", 0.1273, -0.612, -0.5723, 0.163941, 0.1157, 0.0922, (120, 120, 180, 180, 180, 180))


def panda() -> SerialRobot:
    """Franka Emika Panda, modified (Craig) DH, lengths in m, with its flange as the tool.

    DH parameters from Franka's documentation ("Robot and interface
    specifications", Denavit-Hartenberg parameters in Craig's convention):
    ``a = (0, 0, 0, 0.0825, -0.0825, 0, 0.088)``, ``d = (0.333, 0, 0.316, 0,
    0.384, 0, 0)``, ``alpha = (0, -90, 90, 90, -90, 90, 90) deg``. Franka's
    last row, the flange (``d = 0.107``, no joint), is the robot's `tool`
    ``Tz(0.107)``: the last frame is the flange frame (no gripper).
    Joint limits from Franka's datasheet (q4 and q6 are not symmetric), and
    from the same page the joint velocity limits ``vlim = (2.175, 2.175,
    2.175, 2.175, 2.61, 2.61, 2.61) rad/s``, acceleration limits ``alim = (15,
    7.5, 10, 12.5, 15, 20, 20) rad/s^2`` and jerk limits ``jlim = (7500, 3750,
    5000, 6250, 7500, 10000, 10000) rad/s^3``.

    Configurations: ``"home"`` = (0, -45, 0, -135, 0, 90, 45) deg, the
    neutral pose of Franka's examples; ``"ready"`` = (0, -0.3, 0, -2.2, 0, 2.0,
    pi/4) rad (the Robotics Toolbox's ``qr``). All zeros is outside the
    limits of joint 4.

    Examples
    --------
    >>> panda().convention
    'modified'
    """
    deg = _DEG
    rows = [  # (a, alpha, d, qlim in rad)
        (0.0, 0.0, 0.333, (-2.8973, 2.8973)),
        (0.0, -90 * deg, 0.0, (-1.7628, 1.7628)),
        (0.0, 90 * deg, 0.316, (-2.8973, 2.8973)),
        (0.0825, 90 * deg, 0.0, (-3.0718, -0.0698)),
        (-0.0825, -90 * deg, 0.384, (-2.8973, 2.8973)),
        (0.0, 90 * deg, 0.0, (-0.0175, 3.7525)),
        (0.088, 90 * deg, 0.0, (-2.8973, 2.8973)),
    ]
    links = [Link(a=a, alpha=al, d=d, qlim=lim) for a, al, d, lim in rows]
    configs = {"home": np.deg2rad([0, -45, 0, -135, 0, 90, 45]),
               "ready": np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, math.pi / 4])}
    return SerialRobot(links, convention="modified", tool=se3.transl([0.0, 0.0, 0.107]),
                       name="panda", unit="m", configs=configs,
                       vlim=[2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61],
                       alim=[15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0],
                       jlim=[7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])


def iiwa14() -> SerialRobot:
    """KUKA LBR iiwa 14 R820, standard DH, lengths in m, with its flange as the last frame.

    A spherical shoulder (axes 1-3 meet 0.36 m above the base), an elbow
    (joint 4) and a spherical wrist (axes 5-7 meet 0.42 + 0.40 m further
    up): the SRS arm, whose closed form holds q3 fixed (`SerialRobot.ik_all`).
    Link lengths d_bs = 0.360, d_se = 0.420, d_ew = 0.400 and d_wf = 0.126 m
    (base-shoulder, shoulder-elbow, elbow-wrist, wrist-flange) and the joint
    limits (+-170, +-120, +-170, +-120, +-170, +-120, +-175 deg) as published by
    KUKA (LBR iiwa specification) and used with this DH table by Faria,
    Ferreira, Erlhagen, Monteiro and Bicho, "Position-based kinematics for
    7-DoF serial manipulators with global configuration control, joint limit
    and singularity avoidance", Mechanism and Machine Theory 121 (2018):
    ``d = (0.36, 0, 0.42, 0, 0.4, 0, 0.126)``, ``a = 0``,
    ``alpha = (-90, 90, 90, -90, -90, 90, 0) deg``. The last frame is the
    flange frame; its joint directions and zero pose agree with the iiwa URDF
    (tests/data/urdf/kuka_iiwa.urdf, whose tip link 7 sits 0.045 m before the
    flange). Joint speeds (``vlim``) from KUKA's LBR iiwa 14 R820 data sheet:
    85, 85, 100, 75, 130, 135, 135 deg/s; no published acceleration or jerk
    limit (inf).

    Configurations: ``"home"`` = all zeros (the arm straight up, a singular
    pose), ``"ready"`` = (0, 30, 0, -60, 0, 90, 0) deg.

    Examples
    --------
    >>> iiwa14().fk([0, 0, 0, 0, 0, 0, 0])[2, 3].round(3)
    np.float64(1.306)
    """
    deg = _DEG
    d = (0.36, 0.0, 0.42, 0.0, 0.4, 0.0, 0.126)
    alpha = (-90, 90, 90, -90, -90, 90, 0)
    lim = (170, 120, 170, 120, 170, 120, 175)
    links = [Link(d=d[i], alpha=alpha[i] * deg, qlim=(-lim[i] * deg, lim[i] * deg)) for i in range(7)]
    configs = {"home": np.zeros(7), "ready": np.deg2rad([0, 30, 0, -60, 0, 90, 0])}
    return SerialRobot(links, convention="standard", name="iiwa14", unit="m", configs=configs,
                       vlim=np.deg2rad([85, 85, 100, 75, 130, 135, 135]))


def planar(n: int = 2, lengths=None) -> SerialRobot:
    """A planar arm of `n` revolute joints about parallel z axes, standard DH.

    Parameters
    ----------
    n : int, default 2
        Number of joints (>= 1); the default lets ``planar`` be built by name
        like the other models (``kinchain fk planar 0 90 --deg``).
    lengths : array_like, shape (n,), optional
        Link lengths ``a_i`` (unit "m"); all 1 by default.

    Returns
    -------
    SerialRobot
        ``name=f"planar{n}"``, limits +-180 deg (kinchain's choice), configs
        ``"home"`` = zeros (stretched along x). The last frame is the tip of
        link n (x along the last link, no tool).

    Examples
    --------
    >>> planar(2).fk([0, np.pi / 2])[:3, 3].round(12) + 0.0
    array([1., 1., 0.])
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"`n` must be an integer >= 1; got {n!r}.")
    n = int(n)
    if lengths is None:
        lengths = np.ones(n)
    lengths = as_float_array(lengths, "lengths")
    if lengths.shape != (n,) or not np.all(np.isfinite(lengths)):
        raise ValueError(f"`lengths` must be {n} finite numbers; got shape {lengths.shape}.")
    lim = (-math.pi, math.pi)
    links = [Link(a=float(a), qlim=lim) for a in lengths]
    return SerialRobot(links, convention="standard", name=f"planar{n}", unit="m",
                       configs={"home": np.zeros(n)})


def scara() -> SerialRobot:
    """A SCARA arm (revolute, revolute, prismatic, revolute): the Adept Cobra 600, standard DH, m.

    Kinematics and limits of joints 1-3 as in the Robotics Toolbox's
    ``mdl_cobra600`` (P. Corke): ``d1 = 0.387``, ``a1 = 0.325``, ``a2 =
    0.275`` with ``alpha2 = 180 deg`` (so the quill's z points down), joint 3
    prismatic with a stroke of 0..0.210 m, limits +-50 deg and +-88 deg for
    joints 1 and 2. Joint 4 (the quill's rotation) has +-360 deg, kinchain's
    choice. The last frame is frame 4, at the quill's end (no tool).

    Configurations: ``"home"`` = zeros (arm stretched, quill up).

    Examples
    --------
    >>> scara().fk(np.zeros(4))[:3, 3].round(6)
    array([0.6  , 0.   , 0.387])
    """
    deg = _DEG
    links = [
        Link(a=0.325, d=0.387, qlim=(-50 * deg, 50 * deg)),
        Link(a=0.275, alpha=180 * deg, qlim=(-88 * deg, 88 * deg)),
        Link(joint="prismatic", qlim=(0.0, 0.210)),
        Link(qlim=(-2 * math.pi, 2 * math.pi)),
    ]
    return SerialRobot(links, convention="standard", name="scara", unit="m",
                       configs={"home": np.zeros(4)})
