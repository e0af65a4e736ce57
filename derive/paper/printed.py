"""Every checkable formula of the paper, typed once, exactly as printed.

Nothing here is used to build code: the derivation stages compute each
quantity from (1) and compare it with the entry of ``PRINTED`` of the same
equation number. Where they differ the row is an erratum (generated/ERRATA.md)
and the runtime uses the derived expression. Keep the typos: they are the data.
"""

from __future__ import annotations

import sympy as sp

from derive.model import alpha, d, mu1, mu2, phi, r, x1, x2, x3, x4, x5, z1, z2

S, C = sp.sin(phi), sp.cos(phi)


def Sk(k: int) -> sp.Expr:
    """S_k := sin(k phi), notation (12)."""
    return sp.sin(k * phi)


def Ck(k: int) -> sp.Expr:
    """C_k := cos(k phi), notation (11)."""
    return sp.cos(k * phi)


half3 = sp.Rational(3, 2)
rdot, ddot, phidot, qdot2 = sp.symbols("rdot ddot phidot qdot2", real=True)

# ζ of Lemma 1, used by (21)-(22)
zeta = 3 * (x3 + x1 * x2) / (4 * alpha)
s = sp.Symbol("s", positive=True)

PRINTED: dict[str, object] = {
    # Lie brackets (2)-(4)
    "(2)": sp.Matrix([0, 0, 2, 4 * x1, 4 * x2]),
    "(3)": sp.Matrix([0, 0, 0, 6, 0]),
    "(4)": sp.Matrix([0, 0, 0, 0, 6]),
    # virtual first-order form (6)-(7)
    "(6)": (
        sp.Matrix([1, 0, 0, -x3, 0]),
        sp.Matrix([0, 1, 0, 0, -x3]),
        sp.Matrix([0, 0, 1, x1, x2]),
    ),
    "(7)": -x2 * sp.Symbol("u1") + x1 * sp.Symbol("u2"),
    # holonomy 1-forms (8)-(10): (coefficient of dx_a, coefficient of dx_b), and the
    # printed "= ∫ dx_a ∧ dx_b" read as: the change over a closed loop equals 1 × area.
    "(8)": ((-x2, x1), ("x1", "x2"), 1),
    "(9)": ((-x3, x1), ("x1", "x3"), 1),
    "(10)": ((-x3, x2), ("x2", "x3"), 1),
    # figure-8 loops (13)-(17)
    "(13)": r * C,
    "(14)": alpha * r * Sk(2) + d,
    "(15)": alpha * r**2 * (Sk(3) / 6 + half3 * S) - r * d * C,
    "(16)": z1 + alpha * r**3 * (Sk(4) / 24 + Sk(2) / 6 + half3 * phi),
    "(17)": z2
    + alpha**2 * r**3 * (-Ck(5) / 60 + Ck(3) / 4 - sp.Rational(11, 6) * C + sp.Rational(8, 5))
    + alpha * r**2 * d * (Sk(3) / 3 + 3 * S)
    - r * d**2 * C,
    # Lemma 1, inverse (21)-(25); (22) as atan2(second, first) per the text's arctan(x, y)
    "(21)": s**6 + 3 * x1**2 * s**4 - zeta**2 * s**2 - 4 * x1**6,
    "(22)": sp.atan2(zeta / (r**2 + 2 * x1**2), x1 / r),
    "(23)": x2 - r * alpha * Sk(2),
    "(24)": x4 - alpha * r**3 * (Sk(4) / 24 + Sk(2) / 6 + half3 * phi),
    "(25)": x5
    - alpha**2 * r**3 * (-Ck(5) / 60 + Ck(3) / 4 - sp.Rational(11, 6) * C + sp.Rational(8, 5))
    + d * (2 * x3 + d * x1),
    # Lemma 2, (26) and (27)
    "(26)": sp.Matrix(
        [
            C * mu1,
            alpha * (Sk(3) / 6 + half3 * S) * mu1,
            mu2,
            -alpha * r**3 * C * (sp.Rational(3, 24) * Sk(4) + Sk(2) / 2 + half3) * mu1
            + half3 * alpha * r**3 * mu2,
            -(Sk(3) / 6 + half3 * S) * (3 * alpha * r**2 * (Sk(3) / 6 + half3 * S) - r * d * C) * mu1,
        ]
    ),
    "(27)": sp.Matrix(
        [
            C**2 * mu1 - r * S * mu2,
            alpha * (sp.Rational(2, 3) * Sk(3) + 2 * S) * mu1 + 2 * r * alpha * Ck(2) * mu2,
        ]
    ),
    # proof of Lemma 2, (28)-(33); dots are the time derivatives of r, d, phi
    "(28)": C * rdot - r * S * phidot,
    "(29)": alpha * Sk(2) * rdot + 2 * r * alpha * Ck(2) * phidot + qdot2,
    "(30)": (2 * x3 / r + d * C) * rdot
    + (alpha * r**2 / 2 * (Ck(3) + 3 * C) + r * d * S) * phidot
    - r * C * ddot,
    "(31a)": (r * x1 * ddot, (x3 + d * x1) * rdot),
    "(31)": (C * ddot, alpha * (Sk(3) / 6 + half3 * S) * rdot),
    "(32)": sp.Matrix([C * mu1, alpha * (Sk(3) / 6 + half3 * S) * mu1, mu2]),
    "(33) z1 first line": (-x3 * C + alpha * r**2 * (-Sk(4) / 24 + Sk(2) / 3 - sp.Rational(9, 2) * phi))
    * rdot,
    "(33) z2 first line": -(3 * x3**2 + 5 * x1 * d * x3 + 2 * x1**2 * d**2) * mu1 / r**2,
    # pre-rotation (34): theta = arctan(x1(0), x2(0)), read as atan2(x2, x1)
    "(34)": sp.atan2(x2, x1),
    # Lemma 3, (40)-(42): (rdot, ddot, phidot, z1dot, z2dot)
    "(40)": sp.Matrix([C * mu1, 0, mu2, half3 * alpha * r**2 * mu1, 0]),
    "(41)": sp.Matrix(
        [0, sp.Rational(4, 3) * alpha * mu1, mu2, half3 * alpha * r**2 * mu2,
         -sp.Rational(16, 3) * alpha * r**2 * mu1]
    ),
    "(42)": sp.Matrix([0, 0, mu2, half3 * alpha * r**2 * mu2, 0]),
    # Remark 2, (44): z1 for gamma = pi
    "(44)": x4 - alpha * r**3 * (Sk(4) / 24 + Sk(2) / 6 + half3 * (phi + sp.pi)),
}

__all__ = ["PRINTED", "ddot", "phidot", "qdot2", "rdot", "s", "zeta"]
