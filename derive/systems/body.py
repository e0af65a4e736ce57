"""A free-flying rigid body with two momentum wheels at zero total angular momentum ([16]).

The body (inertia J = diag(J1, J2, J3) about its centre, wheels locked, principal axes) carries
two wheels spinning about the body axes b1 = e1 and b2 = cos(alpha) e1 + sin(alpha) e2, of axial
inertias I1, I2, at the rates u1 = r1_dot, u2 = r2_dot. The total angular momentum, in the body
frame J omega + I1 b1 u1 + I2 b2 u2, is zero (it was zero at rest and nothing external acts), which
fixes the body rate omega; the attitude follows R_dot = R [omega]x, i.e. q_dot = 1/2 q * (0, omega).

Chart at q_ref: s = (g, r - r_ref) with g the Gibbs vector of conj(q_ref) * q. The fields are
left-invariant, so in this chart they do not depend on q_ref.
"""

from __future__ import annotations

import sympy as sp

from derive.sphere import quat_mul
from derive.systems.model import HOLD, Model, Param

qw, qx, qy, qz, r1, r2 = STATE = sp.symbols("qw qx qy qz r1 r2", real=True)
J1, J2, J3, I1, I2 = sp.symbols("J1 J2 J3 I1 I2", positive=True)
alpha = sp.Symbol("alpha", real=True)
u1, u2 = sp.symbols("u1 u2", real=True)


def wheel_axes() -> tuple[sp.Matrix, sp.Matrix]:
    return sp.Matrix([1, 0, 0]), sp.Matrix([sp.cos(alpha), sp.sin(alpha), 0])


def body_rate() -> sp.Matrix:
    """omega solving J omega + I1 b1 u1 + I2 b2 u2 = 0 (zero total angular momentum)."""
    w = sp.Matrix(sp.symbols("w1:4", real=True))
    b1, b2 = wheel_axes()
    momentum = sp.diag(J1, J2, J3) * w + I1 * b1 * u1 + I2 * b2 * u2
    sol = sp.solve(list(momentum), list(w), dict=True)[0]
    return sp.Matrix([sol[c] for c in w])


def model() -> Model:
    w = body_rate()
    quat = (qw, qx, qy, qz)
    qdot = quat_mul(quat, (0, w[0], w[1], w[2])) / 2
    rhs = sp.Matrix([*qdot, u1, u2])
    g1, g2 = rhs.diff(u1), rhs.diff(u2)
    s = sp.symbols("s_1:6", real=True)
    ref = tuple(sp.Symbol(f"ref_{c}", real=True) for c in STATE)
    # chart: e = conj(q_ref) * q, g = e_v / e_w; inverse q = q_ref * (1, g) / sqrt(1 + |g|^2)
    e = quat_mul((ref[0], -ref[1], -ref[2], -ref[3]), quat)
    to_chart = sp.Matrix([e[1] / e[0], e[2] / e[0], e[3] / e[0], r1 - ref[4], r2 - ref[5]])
    norm = sp.sqrt(1 + s[0]**2 + s[1]**2 + s[2]**2)
    back = quat_mul(ref[:4], (1 / norm, s[0] / norm, s[1] / norm, s[2] / norm))
    from_chart = sp.Matrix([*back, ref[4] + s[3], ref[5] + s[4]])
    # chart fields: e_dot = 1/2 e * (0, omega), g_dot = (e_v_dot e_w - e_v e_w_dot) / e_w^2 at e = (1, g) / |.|
    ev = sp.symbols("ew ex ey ez", real=True)
    edot = quat_mul(ev, (0, w[0], w[1], w[2])) / 2
    gdot = [sp.expand(sp.simplify(((edot[k + 1] * ev[0] - ev[k + 1] * edot[0]) / ev[0]**2)
                                  .subs({ev[1]: s[0] * ev[0], ev[2]: s[1] * ev[0], ev[3]: s[2] * ev[0]})))
            for k in range(3)]
    chart_rhs = sp.Matrix([*gdot, u1, u2])
    # exact flow: omega is constant in the body frame, R(h) = R exp(h [omega]x)
    speed = sp.sqrt(w[0]**2 + w[1]**2 + w[2]**2)
    half = sp.Piecewise((sp.sin(speed * HOLD / 2) / speed, speed > 0), (HOLD / 2, True))
    turn = (sp.cos(speed * HOLD / 2), half * w[0], half * w[1], half * w[2])
    flow = sp.Matrix([*quat_mul(quat, turn), r1 + u1 * HOLD, r2 + u2 * HOLD])
    return Model(
        name="body", state=STATE, inputs=("r1_dot", "r2_dot"),
        params=(Param(J1, 1.0, "body inertia about e1, wheels locked (kg m^2)"),
                Param(J2, 1.2, "body inertia about e2"), Param(J3, 1.5, "body inertia about e3"),
                Param(I1, 0.1, "axial inertia of wheel 1 (kg m^2), axis b1 = e1"),
                Param(I2, 0.1, "axial inertia of wheel 2, axis b2 = cos(alpha) e1 + sin(alpha) e2"),
                Param(alpha, float(sp.pi / 2), "angle between the wheel axes (rad)")),
        g1=g1, g2=g2,
        reference=("Free-flying body with two momentum wheels at zero angular momentum, Ishikawa & Astolfi, Section "
                   "I, ref. [16]: (qw, qx, qy, qz) the attitude body -> inertial, r1, r2 the wheel angles; inputs "
                   "the wheel rates; body rate omega = -J^-1 (I1 b1 r1_dot + I2 b2 r2_dot)"),
        singular_set="none while the wheel axes are not parallel (sin alpha != 0); the chart covers rotations by "
                     "less than pi",
        singular_function=sp.sin(alpha), chart="attitude", chart_symbols=s, ref_symbols=ref,
        to_chart=to_chart, from_chart=from_chart, chart_g=(chart_rhs.diff(u1), chart_rhs.diff(u2)), flow=flow,
        notes={"omega": w})


__all__ = ["STATE", "body_rate", "model"]
