"""Symbolic forms (sympy, imported inside each function): the slides' closed forms.

`dh_matrix` is the DH link matrix A_i, `euler_matrix` the product of three
elementary rotations for an Euler sequence (the lecture's "Verknüpfung der
Drehmatrizen"), `fk_symbolic` a robot's T6 in the joint symbols q1..qn.
DH constants are converted exactly where they are exact: lengths become the
rationals their decimal digits spell (0.4318 -> 2159/5000), angles that are
rational multiples of pi become that multiple (-pi/2), so ``cos(alpha)``
vanishes instead of leaving 6e-17.

Examples
--------
>>> from kinchain.robot.symbolic import dh_matrix
>>> dh_matrix()[0, :]
Matrix([[cos(theta_i), -sin(theta_i)*cos(alpha_i), sin(alpha_i)*sin(theta_i), a_i*cos(theta_i)]])
"""

from __future__ import annotations

import math

import numpy as np

from .. import so3

__all__ = ["dh_matrix", "euler_matrix", "fk_symbolic", "joint_symbols", "exact"]

def _rot(axis: str, angle):
    import sympy

    c, s = sympy.cos(angle), sympy.sin(angle)
    if axis == "x":
        return sympy.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return sympy.Matrix([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return sympy.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _hom(R=None, p=(0, 0, 0)):
    import sympy

    T = sympy.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = sympy.Matrix(p)
    return T


def dh_matrix(convention: str = "standard", *, theta=None, d=None, a=None, alpha=None):
    """The symbolic DH link matrix A_i (4x4 sympy Matrix).

    Parameters
    ----------
    convention : {"standard", "modified"}
        "standard" (the lecture's): A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha);
        "modified" (Craig): A_i = Rx(alpha) Tx(a) Rz(theta) Tz(d).
    theta, d, a, alpha : sympy expression or number, optional
        Values to use; default the symbols ``theta_i, d_i, a_i, alpha_i``.

    Examples
    --------
    >>> import sympy
    >>> dh_matrix(alpha=-sympy.pi / 2)[:3, :3]
    Matrix([
    [cos(theta_i), 0, -sin(theta_i)],
    [sin(theta_i), 0,  cos(theta_i)],
    [           0, -1,             0]])
    """
    import sympy

    if convention not in ("standard", "modified"):
        raise ValueError(f"`convention` must be 'standard' or 'modified'; got {convention!r}.")
    th, dd, aa, al = sympy.symbols("theta_i d_i a_i alpha_i", real=True)
    th, dd, aa, al = (dflt if v is None else sympy.sympify(v)
                      for v, dflt in ((theta, th), (d, dd), (a, aa), (alpha, al)))
    Rz, Tz, Tx, Rx = _hom(_rot("z", th)), _hom(p=(0, 0, dd)), _hom(p=(aa, 0, 0)), _hom(_rot("x", al))
    return Rz * Tz * Tx * Rx if convention == "standard" else Rx * Tx * Rz * Tz


def euler_matrix(seq: str, angles=None, *, homogeneous: bool = False):
    """The rotation matrix of an Euler sequence as a sympy product.

    Upper case means moving axes (``"ZX'Z''"`` == ``"ZXZ"``: R = Rz(a) Rx(b) Rz(c)),
    lower case fixed axes (``"xyz"``: R = Rz(c) Ry(b) Rx(a), the lecture's
    RPY); see docs/conventions.md#euler-angles. The default angle symbols are
    the lecture's: ``psi, theta, phi`` in the order of `seq`, so
    ``euler_matrix("ZX'Z''")`` is the slide's R_{psi,theta,phi} =
    R_{Z,psi} R_{X',theta} R_{Z'',phi} and ``euler_matrix("xyz")`` its
    R_{phi,theta,psi} = R_{z,phi} R_{y,theta} R_{x,psi}.

    Parameters
    ----------
    seq : str
        One of the 12 valid sequences, upper or lower case, or primed.
    angles : sequence of 3 sympy expressions or numbers, optional
        Angles in the order of `seq` (rad); default ``(psi, theta, phi)``.
    homogeneous : bool
        Return the 4x4 homogeneous form (as on the slides) instead of 3x3.

    Examples
    --------
    >>> euler_matrix("ZX'Z''")[0, 0]
    -sin(phi)*sin(psi)*cos(theta) + cos(phi)*cos(psi)
    """
    import sympy

    # so3's parser: the same 12 sequences, spellings and error text as so3.from_euler; it
    # gives the axes (i, j, k) of the equivalent moving-axes product R_i R_j R_k
    (i, j, k), intrinsic, proper = so3._seq(seq)
    if angles is None:
        angles = sympy.symbols("psi theta phi", real=True)
    angles = [sympy.sympify(v) for v in angles]
    if len(angles) != 3:
        raise ValueError(f"`angles` must hold 3 values; got {len(angles)}.")
    if not intrinsic:
        angles = angles[::-1]   # fixed axes x, y, z by a, b, c == moving Z, Y', X'' by c, b, a
    axes = [i, j, i if proper else k]
    R = _rot("xyz"[axes[0]], angles[0]) * _rot("xyz"[axes[1]], angles[1]) * _rot("xyz"[axes[2]], angles[2])
    return _hom(R) if homogeneous else R


def joint_symbols(n: int):
    """The real symbols q1..qn that `fk_symbolic` uses (a tuple).

    Examples
    --------
    >>> joint_symbols(3)
    (q1, q2, q3)
    """
    import sympy

    return tuple(sympy.symbols(f"q1:{n + 1}", real=True))


def exact(x: float, *, angle: bool = False):
    """A float as an exact sympy number where it is exact.

    Angles that are (to 1e-15) a rational multiple of pi with denominator
    up to 360 become that multiple; other numbers become the rational their
    shortest decimal representation spells (0.4318 -> 2159/5000).

    Examples
    --------
    >>> exact(0.4318), exact(math.pi / 2, angle=True), exact(-90 * math.pi / 180, angle=True)
    (2159/5000, pi/2, -pi/2)
    """
    import sympy

    x = float(x)
    if angle and x != 0.0:
        r = sympy.Rational(x / math.pi).limit_denominator(360)
        if abs(float(r) * math.pi - x) <= 1e-15 * max(1.0, abs(x)):
            return r * sympy.pi
    return sympy.Rational(repr(x)) if math.isfinite(x) else sympy.Float(x)


def _exact_pose(T: np.ndarray):
    import sympy

    return sympy.Matrix(4, 4, [0 if abs(v) < 1e-15 else exact(v) for v in np.asarray(T).ravel()])


def fk_symbolic(robot, simplify: bool = True):
    """T_base_tool of `robot` as a 4x4 sympy Matrix in the joint symbols q1..qn.

    Parameters
    ----------
    robot : SerialRobot
        DH-built robots use their DH table with exact constants (`exact`);
        other chains use their compiled transforms.
    simplify : bool
        Expand every entry and collect sums of angles (sympy's ``TR10i``:
        cos(q2)cos(q3) - sin(q2)sin(q3) becomes cos(q2 + q3)); fast, but not
        a full ``sympy.simplify``, which you can still apply yourself.

    Returns
    -------
    sympy.Matrix, shape (4, 4)

    Examples
    --------
    >>> from kinchain import models
    >>> T6 = fk_symbolic(models.lecture_arm())
    >>> T6[2, 0]
    -sin(q2 + q3)*cos(q4)
    """
    import sympy

    q = joint_symbols(robot.n)
    if robot.links is not None:
        T = _exact_pose(robot.chain.base)
        for lk, qi in zip(robot.links, q):
            T = T * _dh_link(lk, qi, robot.convention)
        T = T * _exact_pose(robot.chain.tool)
    else:
        T = _chain_fk(robot.chain, q)
    if simplify:
        from sympy.simplify.fu import TR10i

        T = T.applyfunc(lambda e: TR10i(sympy.expand(e)) if e.free_symbols else e)
    return T


def _dh_link(lk, qi, convention: str):
    a, d = exact(lk.a), exact(lk.d)
    theta, alpha = exact(lk.theta, angle=True), exact(lk.alpha, angle=True)
    if lk.joint == "revolute":
        theta = theta + qi + exact(lk.offset, angle=True)
    else:
        d = d + qi + exact(lk.offset)
    return dh_matrix(convention, theta=theta, d=d, a=a, alpha=alpha)


def _chain_fk(chain, q):
    """base @ prod(pre @ motion @ post) @ tool with the joint values v = coupling q + qoffset."""
    import sympy

    qv = sympy.Matrix(q)
    v = (sympy.Matrix(chain.coupling.tolist()).applyfunc(exact) * qv) if chain.coupling is not None else qv
    T = _exact_pose(chain.base)
    for i in range(chain.n_motions):
        axis = sympy.Matrix([exact(c) for c in chain.axis[i]])
        vi = v[i] + exact(chain.qoffset[i], angle=not chain.prismatic[i])
        if chain.prismatic[i]:
            M = _hom(p=axis * vi)
        else:
            K = sympy.Matrix([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            M = _hom(sympy.eye(3) + sympy.sin(vi) * K + (1 - sympy.cos(vi)) * K * K)
        T = T * _exact_pose(chain.pre[i]) * M * _exact_pose(chain.post[i])
    return T * _exact_pose(chain.tool)
