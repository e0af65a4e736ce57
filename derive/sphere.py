"""The rolling sphere of Fig. 1 in a chart of SO(3) at the target, through derive.nilpotent onto (1).

Conventions (docs/sphere.md): state q = (x, y, qw, qx, qy, qz), the contact point and the unit
quaternion of R (body -> space); inputs (u1, u2), the velocity of the contact point; the ball turns
with the space-frame angular velocity omega = (-u2, u1, 0) / rho, so x_dot = u1, y_dot = u2,
q_dot = 1/2 (0, omega) * q (Hamilton product).

The target (x_t, y_t, q_t) is reduced to the identity at the origin: the error state
(x - x_t, y - y_t, q * conj(q_t)) obeys the same equations (R -> R R_t^T commutes with the left
action omega x R), so one derivation at the identity serves every target. Lengths are divided by
rho (inputs too), which makes the derivation free of rho. The chart of SO(3) is the Gibbs
(Rodrigues) vector g = (qx, qy, qz) / qw, in which the kinematics is polynomial:
g_dot = 1/2 (omega + omega x g + (omega . g) g); it covers every rotation by less than pi.
"""

from __future__ import annotations

import sympy as sp

from derive import nilpotent
from derive.codegen.spec import Arg, Spec
from derive.model import X, h1, h2

# state of the sphere and its chart
px, py, qw, qx, qy, qz = Q = sp.symbols("px py qw qx qy qz", real=True)
tx, ty, tw, tqx, tqy, tqz = QT = sp.symbols("tx ty tw tqx tqy tqz", real=True)
s1, s2, g1, g2, g3 = S = sp.symbols("s1 s2 g1 g2 g3", real=True)
v1, v2 = V = sp.symbols("v1 v2", real=True)  # inputs divided by rho
rho = sp.Symbol("rho", positive=True)
u1, u2 = U = sp.symbols("u1 u2", real=True)


def quat_mul(a, b) -> sp.Matrix:
    """Hamilton product a * b of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return sp.Matrix([aw * bw - ax * bx - ay * by - az * bz,
                      aw * bx + ax * bw + ay * bz - az * by,
                      aw * by - ax * bz + ay * bw + az * bx,
                      aw * bz + ax * by - ay * bx + az * bw])


def omega(in1, in2, radius=1) -> sp.Matrix:
    """Space-frame angular velocity of rolling without slipping or spinning."""
    return sp.Matrix([-in2, in1, 0]) / radius


def quaternion_rhs() -> sp.Matrix:
    """q_dot of the convention, in the state Q with inputs U and radius rho (shape (6,))."""
    w = omega(u1, u2, rho)
    qdot = quat_mul((0, w[0], w[1], w[2]), (qw, qx, qy, qz)) / 2
    return sp.Matrix([u1, u2, *qdot])


def chart_fields() -> tuple[sp.Matrix, sp.Matrix]:
    """The two fields in the chart S = (x/rho, y/rho, g), derived from q_dot, for rho = 1."""
    w = omega(v1, v2)
    qdot = quat_mul((0, w[0], w[1], w[2]), (qw, qx, qy, qz)) / 2
    # g = v / qw: g_dot = (v_dot qw - v qw_dot) / qw^2, then substitute v = g qw
    gdot = [(qdot[k + 1] * qw - (qx, qy, qz)[k] * qdot[0]) / qw**2 for k in range(3)]
    gdot = [sp.expand(sp.simplify(e.subs({qx: g1 * qw, qy: g2 * qw, qz: g3 * qw}))) for e in gdot]
    rhs = sp.Matrix([v1, v2, *gdot])
    return rhs.diff(v1), rhs.diff(v2)


def error_chart() -> sp.Matrix:
    """S of the error state: ((x - x_t)/rho, (y - y_t)/rho, Gibbs vector of q * conj(q_t))."""
    e = quat_mul((qw, qx, qy, qz), (tw, -tqx, -tqy, -tqz))
    return sp.Matrix([(px - tx) / rho, (py - ty) / rho, e[1] / e[0], e[2] / e[0], e[3] / e[0]])


def derive_sphere() -> nilpotent.Nilpotent:
    """The pipeline at the identity, onto (1)."""
    F1, F2 = chart_fields()
    return nilpotent.nilpotent_pipeline((F1, F2), S, (0, 0, 0, 0, 0), (h1, h2), X, name="w")


A_Q = Arg("q", Q, "sphere state (x, y, qw, qx, qy, qz): contact point and unit quaternion body -> space")
A_QT = Arg("q_target", QT, "target state (x, y, qw, qx, qy, qz)")
A_RHO = Arg("rho", (rho,), "radius rho > 0", vector=False)
A_U = Arg("u", U, "velocity (u1, u2) of the contact point")
A_S = Arg("s", S, "chart (x/rho, y/rho, g1, g2, g3) of the error state, g the Gibbs vector")
A_X = Arg("x", X, "state (x1, ..., x5) of (1)")
A_W = Arg("w", tuple(sp.symbols("w1:6", real=True)), "privileged coordinates (w1, ..., w5)")


def sphere_specs(figs=None, invs=None, dyns=None) -> list[Spec]:
    """The generated functions of the sphere (NumPy, CasADi, C); a catalogue source of derive/specs.py
    (the derivation of (1)'s transform, figs, invs, dyns, is not needed)."""
    nil = derive_sphere()
    F = sp.Matrix.hstack(*nil.fields)
    from derive import lie

    b12 = lie.lie_bracket(nil.fields[0], nil.fields[1], S)
    B = sp.Matrix.hstack(b12, lie.lie_bracket(nil.fields[0], b12, S), lie.lie_bracket(nil.fields[1], b12, S))
    wsubs = dict(zip(nil.z, A_W.symbols, strict=True))
    Zhat = sp.Matrix.hstack(*nil.Zhat).subs(wsubs, simultaneous=True)
    return [
        Spec("crosschain_sphere_f", [A_Q, A_U, A_RHO], list(quaternion_rhs()), (6,),
             "Rolling sphere: (x_dot, y_dot, q_dot), q_dot = 1/2 (0, omega) * q, omega = (-u2, u1, 0)/rho.",
             "q_dot"),
        Spec("crosschain_sphere_error_chart", [A_Q, A_QT, A_RHO], list(error_chart()), (5,),
             "Chart of the error state: ((x - x_t)/rho, (y - y_t)/rho, Gibbs vector of q * conj(q_t)).",
             "s", singular=True),
        Spec("crosschain_sphere_fields", [A_S], list(F), (5, 2),
             "The sphere's two fields in the chart s (inputs u / rho), derived from q_dot.", "[X1 X2]"),
        Spec("crosschain_sphere_brackets", [A_S], list(B), (5, 3),
             "[X1, X2], [X1, [X1, X2]], [X2, [X1, X2]] in the chart s.", "brackets as columns"),
        Spec("crosschain_sphere_privileged", [A_S], list(nil.z_of_x), (5,),
             "Privileged coordinates w(s) at the target (weights 1, 1, 2, 3, 3).", "w"),
        Spec("crosschain_sphere_approx_fields", [A_W], list(Zhat), (5, 2),
             "Nilpotent approximation of the sphere in privileged coordinates w.", "[Zhat1 Zhat2]"),
        Spec("crosschain_sphere_to_x", [A_S], list(nil.xi_of_x), (5,),
             "The chart s in the coordinates of (1): the approximation's fields map onto h1, h2.", "x of (1)"),
        Spec("crosschain_sphere_from_x", [A_X], list(nil.x_of_xi), (5,),
             "Inverse of crosschain_sphere_to_x (polynomial).", "s"),
    ]


__all__ = ["chart_fields", "derive_sphere", "error_chart", "quaternion_rhs", "sphere_specs"]
