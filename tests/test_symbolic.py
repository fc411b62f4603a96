"""Symbolic forms against the slides' closed forms and against the numeric kernels."""

from __future__ import annotations

import numpy as np
import pytest

sympy = pytest.importorskip("sympy")

import kinchain  # noqa: E402
from kinchain import models, se3, so3  # noqa: E402
from kinchain.robot.chain import chain_from_dh  # noqa: E402
from kinchain.robot.link import Link  # noqa: E402
from kinchain.robot.serial import SerialRobot  # noqa: E402
from kinchain.robot.symbolic import dh_matrix, euler_matrix, exact, fk_symbolic, joint_symbols  # noqa: E402

C, S = sympy.cos, sympy.sin


def _zero(expr) -> bool:
    return sympy.simplify(sympy.expand(expr)) == 0


def _same(A, B) -> bool:
    return A.shape == B.shape and all(_zero(a - b) for a, b in zip(A, B))


def _numeric(T, q, values):
    return np.array(sympy.lambdify(q, T, "numpy")(*values), dtype=float)


def test_dh_matrix_is_the_slides():
    th, d, a, al = sympy.symbols("theta_i d_i a_i alpha_i", real=True)
    slide = sympy.Matrix([[C(th), -S(th) * C(al), S(th) * S(al), a * C(th)],
                          [S(th), C(th) * C(al), -C(th) * S(al), a * S(th)],
                          [0, S(al), C(al), d],
                          [0, 0, 0, 1]])
    assert _same(dh_matrix(), slide)
    # the slide's A_1 with alpha_1 = -90 deg
    A1 = dh_matrix(alpha=-sympy.pi / 2)
    assert A1[:3, :3] == sympy.Matrix([[C(th), 0, -S(th)], [S(th), 0, C(th)], [0, -1, 0]])


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_dh_matrix_matches_se3(convention, rng):
    theta, d, a, alpha = rng.uniform(-2, 2, 4)
    A = np.array(dh_matrix(convention, theta=theta, d=d, a=a, alpha=alpha).evalf(), dtype=float)
    ref = (se3.from_dh(theta=theta, d=d, a=a, alpha=alpha) if convention == "standard"
           else se3.from_mdh(alpha=alpha, a=a, theta=theta, d=d))
    np.testing.assert_allclose(A, ref, atol=1e-14)


def test_lecture_T6_first_column_is_the_slides():
    T6 = models.lecture_arm().fk_symbolic()
    q1, q2, q3, q4 = joint_symbols(4)
    c23 = C(q2) * C(q3) - S(q2) * S(q3)
    s23 = S(q2) * C(q3) + C(q2) * S(q3)
    # The slide prints row 2 with (sin q2 cos q3 + cos q2 sin q3); multiplying out its own
    # A1..A4 gives (cos q2 cos q3 - sin q2 sin q3) there, as in row 1 (a typo on the slide).
    assert _zero(T6[0, 0] - (C(q1) * C(q4) * c23 - S(q1) * S(q4)))
    assert _zero(T6[1, 0] - (S(q1) * C(q4) * c23 + C(q1) * S(q4)))
    assert _zero(T6[2, 0] - (-C(q4) * s23))
    assert list(T6[3, :]) == [0, 0, 0, 1]
    assert not T6.atoms(sympy.Float), "DH constants should be exact"


def test_lecture_T6_is_the_slides_product():
    q1, q2, q3, q4 = joint_symbols(4)
    # A1..A4 exactly as printed on the slide "Bestimmung der Transformationsmatrix T6"
    A1 = sympy.Matrix([[C(q1), 0, -S(q1), 20 * C(q1)], [S(q1), 0, C(q1), 20 * S(q1)], [0, -1, 0, 100], [0, 0, 0, 1]])
    A2 = sympy.Matrix([[C(q2), -S(q2), 0, 160 * C(q2)], [S(q2), C(q2), 0, 160 * S(q2)], [0, 0, 1, 0], [0, 0, 0, 1]])
    A3 = sympy.Matrix([[C(q3), 0, S(q3), 0], [S(q3), 0, -C(q3), 0], [0, 1, 0, 28], [0, 0, 0, 1]])
    A4 = sympy.Matrix([[C(q4), -S(q4), 0, 0], [S(q4), C(q4), 0, 0], [0, 0, 1, 250], [0, 0, 0, 1]])
    assert _same(fk_symbolic(models.lecture_arm()), A1 * A2 * A3 * A4)
    assert _same(fk_symbolic(models.lecture_arm(), simplify=False), A1 * A2 * A3 * A4)


def test_lecture_T6_evaluates_to_lecture_numbers(lecture):
    arm = models.lecture_arm()
    T6, q = arm.fk_symbolic(), joint_symbols(4)
    for case in lecture["toy_arm"]["cases"]:
        np.testing.assert_allclose(_numeric(T6, q, np.deg2rad(case["q"])), case["T"], atol=5.01e-5)   # 4 decimals


def _random_modified_robot(rng):
    links = [Link(a=0.3, alpha=0.4, d=0.1, theta=0.2, offset=0.1),
             Link(a=0.1, alpha=-np.pi / 2, d=0.2, theta=0.3, joint="prismatic", offset=0.05),
             Link(a=0.0, alpha=np.pi / 2, d=0.15, offset=-0.3),
             Link(a=0.2, alpha=0.0, d=0.0, joint="prismatic")]
    base = se3.transl([0.1, -0.2, 0.3]) @ se3.rotz(0.7)
    tool = se3.transl([0.0, 0.0, 0.05]) @ se3.rotx(-0.4)
    return SerialRobot(links, convention="modified", base=base, tool=tool)


@pytest.mark.parametrize("make", [models.lecture_arm, models.puma560, models.stanford, models.scara,
                                  _random_modified_robot], ids=lambda f: f.__name__)
def test_fk_symbolic_evaluates_to_fk(make, rng):
    robot = make(rng) if make is _random_modified_robot else make()
    T, q = fk_symbolic(robot), joint_symbols(robot.n)
    lo, hi = np.maximum(robot.qlim[:, 0], -1.5), np.minimum(robot.qlim[:, 1], 1.5)
    for values in rng.uniform(lo, hi, size=(5, robot.n)):
        np.testing.assert_allclose(_numeric(T, q, values), robot.fk(values), atol=1e-9)


def test_fk_symbolic_of_a_chain_robot(rng):
    src = _random_modified_robot(rng)
    robot = SerialRobot.from_chain(chain_from_dh(src.links, "modified", base=src.chain.base, tool=src.chain.tool))
    T, q = fk_symbolic(robot), joint_symbols(robot.n)
    values = rng.uniform(-1, 1, robot.n)
    np.testing.assert_allclose(_numeric(T, q, values), robot.fk(values), atol=1e-9)


def test_exact_constants():
    assert exact(-np.pi / 2, angle=True) == -sympy.pi / 2
    assert exact(np.deg2rad(15), angle=True) == sympy.pi / 12
    assert exact(0.4318) == sympy.Rational(2159, 5000)
    assert exact(0.3, angle=True) == sympy.Rational(3, 10)
    T = models.puma560().fk_symbolic()
    assert not T.atoms(sympy.Float)
    q = joint_symbols(6)
    # Puma at qz, exactly: x = a2 + a3, y = -d3, z = d4
    assert list(T[:3, 3].subs({s: 0 for s in q})) == [sympy.Rational(4521, 10000),
                                                      -sympy.Rational(15005, 100000), sympy.Rational(2159, 5000)]


PSI, THETA, PHI = sympy.symbols("psi theta phi", real=True)


def test_euler_zxz_is_the_slides():
    slide = sympy.Matrix([
        [C(PSI) * C(PHI) - S(PSI) * C(THETA) * S(PHI), -C(PSI) * S(PHI) - S(PSI) * C(THETA) * C(PHI),
         S(PSI) * S(THETA)],
        [S(PSI) * C(PHI) + C(PSI) * C(THETA) * S(PHI), -S(PSI) * S(PHI) + C(PSI) * C(THETA) * C(PHI),
         -C(PSI) * S(THETA)],
        [S(THETA) * S(PHI), S(THETA) * C(PHI), C(THETA)]])
    for seq in ("ZX'Z''", "Z-X'-Z''", "ZXZ"):
        assert _same(euler_matrix(seq), slide)
    H = euler_matrix("ZX'Z''", homogeneous=True)
    assert H.shape == (4, 4) and _same(H[:3, :3], slide) and list(H[3, :]) == [0, 0, 0, 1]


def test_euler_xyz_is_the_slides_rpy():
    slide = sympy.Matrix([
        [C(PHI) * C(THETA), C(PHI) * S(THETA) * S(PSI) - S(PHI) * C(PSI), C(PHI) * S(THETA) * C(PSI) + S(PHI) * S(PSI)],
        [S(PHI) * C(THETA), S(PHI) * S(THETA) * S(PSI) + C(PHI) * C(PSI), S(PHI) * S(THETA) * C(PSI) - C(PHI) * S(PSI)],
        [-S(THETA), C(THETA) * S(PSI), C(THETA) * C(PSI)]])
    assert _same(euler_matrix("xyz"), slide)
    # moving axes X Y' Z'' equal fixed axes z, y, x in reverse (equation 6 on the slides)
    assert _same(euler_matrix("XYZ", [PSI, THETA, PHI]), euler_matrix("zyx", [PHI, THETA, PSI]))


def test_public_module_name_is_kinchain_symbolic():
    # the public spelling is kinchain.symbolic.euler_matrix / dh_matrix; both import paths give one function
    import kinchain.robot.symbolic as impl
    import kinchain.symbolic as public
    assert kinchain.symbolic is public
    assert public.euler_matrix is impl.euler_matrix and public.dh_matrix is impl.dh_matrix
    assert _same(public.euler_matrix("ZX'Z''"), euler_matrix("ZXZ"))


def test_euler_numeric_lecture_example(lecture):
    R = euler_matrix("XYZ", np.deg2rad([50, 30, 20]))
    # the lecture prints 4 decimals: agreement to half a unit of the last digit
    np.testing.assert_allclose(np.array(R.evalf(), dtype=float), lecture["moving_vs_fixed_axes"]["R"], atol=5.01e-5)


SEQS = [s for s in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX", "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ")]


@pytest.mark.parametrize("seq", SEQS + [s.lower() for s in SEQS])
def test_euler_matches_so3_for_all_24(seq, rng):
    angles = rng.uniform(-np.pi, np.pi, 3)
    R = np.array(euler_matrix(seq, angles.tolist()).evalf(), dtype=float)
    np.testing.assert_allclose(R, so3.from_euler(seq, angles), atol=1e-12)


@pytest.mark.parametrize("seq", ["XXY", "xYz", "ABC", "ZX'Z", "zx'z''", 5])
def test_euler_bad_sequence(seq):
    with pytest.raises(ValueError, match=r"`seq` must be one of the 12 axis sequences.*; got"):
        euler_matrix(seq)


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"`convention` must be 'standard' or 'modified'; got 'mdh'"):
        dh_matrix("mdh")
    with pytest.raises(ValueError, match=r"`angles` must hold 3 values; got 2"):
        euler_matrix("XYZ", [1, 2])


def test_lazy_module_access():
    assert kinchain.symbolic.dh_matrix is dh_matrix
