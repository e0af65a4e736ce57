"""The published models as quoted (issue 18 and the literature note models.md): formulas as data.

Nothing here is used to build a system; derive/systems/check.py compares each with the derivation
of derive/systems/<machine>.py and records every difference in generated/systems/SYSTEMS.md.
"""

from __future__ import annotations

import sympy as sp

from derive.systems import body, monge, snake, trailer

cos, sin, tan = sp.cos, sp.sin, sp.tan


def snake_quoted() -> dict:
    _x, _y, th, q1, q2 = snake.STATE
    h0, h1, h2 = snake.h0, snake.h1, snake.h2
    D = h0 * sin(q2) - h1 * sin(q1 - q2) - h2 * sin(q1)
    a = h1 * cos(q1 - q2) + h2 * cos(q1)
    g1 = sp.Matrix([-h0 * a * cos(th) / D, -h0 * a * sin(th) / D, (h1 * sin(q1 - q2) + h2 * sin(q1)) / D, 1, 0])
    b = h0 * cos(q1) + h1
    g2 = sp.Matrix([-h2 * b * cos(th) / D, -h2 * b * sin(th) / D, h2 * sin(q1) / D, 0, 1])
    return {"D": D, "g1": g1, "g2": g2, "det": (h0 * h1 * h2)**2 / D**4, "source": "issue 18; models.md §2"}


def trailer_quoted() -> dict:
    _x1, _x2, phi, t1, t2 = trailer.STATE
    d0, l1, d1, l2 = trailer.d0, trailer.l1, trailer.d1, trailer.l2
    f1 = sp.Matrix([cos(phi), sin(phi), 0, sin(phi - t1) / l1,
                    sin(phi - t2) / l2 - (d1 + l1) * sin(phi - t1) * cos(t1 - t2) / (l1 * l2)])
    f2 = sp.Matrix([0, 0, 1, -d0 * cos(phi - t1) / l1,
                    d0 * (d1 + l1) * cos(phi - t1) * cos(t1 - t2) / (l1 * l2) - d0 * cos(phi - t2) / l2])
    b1, b2 = phi - t1, t1 - t2
    sigma = d1**2 * (d0 + l1 * cos(b1)) * sin(b2) - l1**2 * (l2 + d1 * cos(b2)) * sin(b1)
    return {"g1": f1, "g2": f2, "sigma": sigma, "det": d0**2 * sigma / (l1**5 * l2**3),
            "source": "issue 18 (Zuyev & Grushkovskaya eqs. (2)-(3)); models.md §3"}


def body_quoted() -> dict:
    """omega_b = -J^-1 (I1 b1 u1 + I2 b2 u2) (issue); the ZYX fields and det of models.md §4 (b_i = e_i)."""
    b1, b2 = body.wheel_axes()
    J = sp.diag(body.J1, body.J2, body.J3)
    omega = -J.inv() * (body.I1 * b1 * body.u1 + body.I2 * b2 * body.u2)
    psi, th, ph = sp.symbols("psi th ph", real=True)
    c1, c2 = body.I1 / body.J1, body.I2 / body.J2
    k1 = sp.Matrix([0, 0, -c1, 1, 0])
    k2 = sp.Matrix([-c2 * sin(ph) / cos(th), -c2 * cos(ph), -c2 * sin(ph) * tan(th), 0, 1])
    return {"omega": omega, "zyx": (psi, th, ph), "k1": k1, "k2": k2, "det_zyx": -c1**4 * c2**4 / cos(th),
            "source": "issue 18; models.md §4"}


def monge_quoted() -> dict:
    _x, _y, p, q, _z = monge.STATE
    F = q**2 / 2 + q**3 / 6
    return {"g1": sp.Matrix([1, p, q, 0, F]), "g2": sp.Matrix([0, 0, 0, 1, 0]), "source": "issue 18"}


def sphere_quoted() -> dict:
    """models.md §1, quaternion chart (scalar first, omega in the space frame)."""
    rho = sp.Symbol("rho", positive=True)
    q0, q1, q2, q3 = sp.symbols("qw qx qy qz", real=True)
    h1 = sp.Matrix([1, 0, -q2 / (2 * rho), q3 / (2 * rho), q0 / (2 * rho), -q1 / (2 * rho)])
    h2 = sp.Matrix([0, 1, q1 / (2 * rho), -q0 / (2 * rho), q3 / (2 * rho), -q2 / (2 * rho)])
    h12 = sp.Matrix([0, 0, q3, q2, -q1, -q0]) / (2 * rho**2)
    return {"g1": h1, "g2": h2, "g12": h12, "rho": rho, "quat": (q0, q1, q2, q3), "source": "models.md §1"}


__all__ = ["body_quoted", "monge_quoted", "snake_quoted", "sphere_quoted", "trailer_quoted"]
