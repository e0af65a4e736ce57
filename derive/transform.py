"""The figure-8 coordinates (13)-(17), their inverse (21)-(25) and Jacobian.

x(xi) is built as the end point of a path of (1): start at the point
(0, d, 0, z1, z2) of sigma1, move radially to radius r at phi = gamma, then
follow the figure-8 loop (13)-(14) from gamma to phi. Along any planar path
q(t) = (x1, x2) the remaining states follow from (1) with u = qdot:
dx_k = h1_k dx1 + h2_k dx2. This construction is what makes z constant while
mu1 = 0 and keeps z = 0 while r shrinks at phi = gamma (Case 2); it reproduces
(15)-(16) exactly and fixes the constants the printed integrals omit.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.model import GAMMAS, XI, alpha, d, h1, h2, phi, r, x1, x2, x3, x4, x5, z1, z2

_t = sp.Symbol("t", real=True)


def _integrate(expr: sp.Expr, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
    """Definite integral in _t of a trigonometric polynomial."""
    integrand = sp.expand(sp.expand_trig(sp.expand(expr)))
    return sp.expand(sp.integrate(integrand, (_t, lower, upper)))


def integrate_along(q1: sp.Expr, q2: sp.Expr, t0: sp.Expr, t1: sp.Expr,
                    base: tuple[sp.Expr, sp.Expr, sp.Expr]) -> tuple[sp.Expr, ...]:
    """(x3, x4, x5) at t = t1 of the solution of (1) along q(t) = (q1, q2).

    q1, q2 are expressions in the module's dummy ``_t``; base holds (x3, x4, x5)
    at t0. x3 is integrated first since dx4 and dx5 depend on it.
    """
    dq1, dq2 = sp.diff(q1, _t), sp.diff(q2, _t)
    on_path = {x1: q1, x2: q2}
    x3_t = base[0] + _integrate((h1[2] * dq1 + h2[2] * dq2).subs(on_path), t0, _t)
    on_path[x3] = x3_t
    x4_t = base[1] + _integrate((h1[3] * dq1 + h2[3] * dq2).subs(on_path), t0, _t)
    x5_t = base[2] + _integrate((h1[4] * dq1 + h2[4] * dq2).subs(on_path), t0, _t)
    return tuple(sp.expand(e.subs(_t, t1)) for e in (x3_t, x4_t, x5_t))


def loop_q(angle: sp.Expr) -> tuple[sp.Expr, sp.Expr]:
    """(13)-(14): the figure-8 loop of size r, offset d, at path parameter angle."""
    return r * sp.cos(angle), alpha * r * sp.sin(2 * angle) + d


def to_multiple_angles(expr: sp.Expr) -> sp.Expr:
    """Rewrite powers of sin/cos as sums of sin(k phi), cos(k phi), as the paper prints."""
    return sp.expand(sp.fu(sp.expand(expr), measure=lambda e: e.count_ops()))


@dataclass(frozen=True)
class Figure8:
    """The transform for one gamma: x(xi), its inverse pieces and Jacobian."""

    gamma_key: str
    gamma_c: sp.Expr
    x: sp.Matrix  # x(xi), (13)-(17) [and (44) with its z2 companion for gamma = pi]
    F: tuple[sp.Expr, sp.Expr, sp.Expr]  # x3, x4 - z1, x5 - z2 as functions of (r, d, phi)
    jacobian: sp.Matrix
    det_jacobian: sp.Expr


def figure8(gamma_key: str) -> Figure8:
    """Derive x(xi) for gamma in {"0", "pi"} by integrating (1) along the path."""
    gamma_c = GAMMAS[gamma_key]
    s_ = sp.Symbol("s_", nonnegative=True)
    # radial segment at phi = gamma_c, from radius 0 to r (x2 = d along it)
    qr1, qr2 = (s_ * sp.cos(gamma_c), alpha * s_ * sp.sin(2 * gamma_c) + d)
    radial = integrate_along(qr1.subs(s_, _t), qr2.subs(s_, _t), 0, r, (0, 0, 0))
    # loop arc from gamma_c to phi
    ql1, ql2 = loop_q(_t)
    F = integrate_along(ql1, ql2, gamma_c, phi, radial)
    F = tuple(to_multiple_angles(e) for e in F)
    q1, q2 = loop_q(phi)
    x = sp.Matrix([q1, q2, F[0], z1 + F[1], z2 + F[2]])
    J = x.jacobian(sp.Matrix(XI))
    det = sp.factor(sp.trigsimp(sp.expand(J.det())))
    return Figure8(gamma_key, gamma_c, x, F, J, det)


def literal_loop_integrals(x3_printed: sp.Expr) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The first lines of (15)-(17) read literally: integrals along the loop from phi = 0,
    each using x3_printed, the closed form of x3 printed in (15) (as (16)-(17) do)."""
    q1, q2 = loop_q(_t)
    x3_lit = _integrate((h1[2] * sp.diff(q1, _t) + h2[2] * sp.diff(q2, _t)).subs({x1: q1, x2: q2}),
                        0, phi)
    x3_closed = x3_printed.subs(phi, _t)
    on_path = {x1: q1, x2: q2, x3: x3_closed}
    x4_lit = _integrate((h1[3] * sp.diff(q1, _t) + h2[3] * sp.diff(q2, _t)).subs(on_path), 0, phi)
    x5_lit = _integrate((h1[4] * sp.diff(q1, _t) + h2[4] * sp.diff(q2, _t)).subs(on_path), 0, phi)
    return x3_lit, x4_lit, x5_lit


# --- inverse (Lemma 1) -------------------------------------------------------------------

w = sp.Symbol("w", nonnegative=True)  # w = r**2
zeta_sym = sp.Symbol("zeta", real=True)


@dataclass(frozen=True)
class Inverse:
    """Pieces of x -> xi: zeta, the cubic in w = r^2, its root, phi, d, z."""

    zeta: sp.Expr  # a function of x with zeta(x(xi)) free of d
    zeta_on_loop: sp.Expr  # zeta(x(xi))
    cubic: sp.Expr  # polynomial in w whose positive root is r^2
    r_closed: sp.Expr  # trigonometric root of the cubic, as a function of x
    phi_raw: sp.Expr  # atan2 in (-pi, pi]
    d: sp.Expr
    z: tuple[sp.Expr, sp.Expr]  # as functions of (x, r, d, phi) for the gamma's branch


def inverse(fig: Figure8) -> Inverse:
    """Derive Lemma 1 from x(xi): eliminate d, then phi, to get a polynomial in r."""
    xs = fig.x
    # x3 + x1 x2 on the loop does not depend on d: the combination the inverse starts from
    combo = sp.simplify(sp.expand(xs[2] + xs[0] * xs[1]))
    if combo.has(d):
        raise ValueError("x3 + x1*x2 depends on d: the inverse construction fails")
    zeta = 3 * (x3 + x1 * x2) / (4 * alpha)  # normalised so that zeta = r^2 S (1 + 2 C^2)
    zeta_loop = sp.factor(sp.trigsimp(sp.expand(zeta.subs({x1: xs[0], x2: xs[1], x3: xs[2]}))))
    # on the loop C = x1/r and S = zeta / (r^2 (1 + 2 C^2)); S^2 + C^2 = 1 gives the cubic
    c_ = x1 / r
    s_ = zeta_sym / (r**2 * (1 + 2 * c_**2))
    check = sp.simplify(zeta_loop - r**2 * sp.sin(phi) * (1 + 2 * sp.cos(phi) ** 2))
    if check != 0:
        raise ValueError(f"zeta on the loop is not r^2 S (1 + 2C^2): residual {check}")
    num = sp.numer(sp.together(s_**2 + c_**2 - 1))
    cubic = sp.Poly(sp.expand(-num.subs(r, sp.sqrt(w))), w)
    cubic = sp.expand(cubic.as_expr() / cubic.LC())
    # closed-form largest root (the only positive one): w = y - a, y^3 + p y + q = 0
    a = x1**2
    m = a**2 + zeta_sym**2 / 3  # -p/3
    q = a * (zeta_sym**2 - 2 * a**2)
    arg = -q / (2 * m ** sp.Rational(3, 2))
    y = 2 * sp.sqrt(m) * sp.cos(sp.acos(arg) / 3)
    residual = sp.simplify(sp.expand(cubic.subs(w, y - a) - (y**3 - 3 * m * y + q)))
    if residual != 0:
        raise ValueError("depressed cubic mismatch")
    r_closed = sp.sqrt(y - a)
    phi_raw = sp.atan2(r * zeta_sym, x1 * (r**2 + 2 * x1**2))  # = atan2(S, C) times r(r^2+2x1^2) > 0
    d_inv = x2 - (xs[1] - d)  # d = x2 - alpha r S2
    z1_inv = x4 - fig.F[1]
    z2_inv = x5 - fig.F[2]
    return Inverse(zeta, zeta_loop, cubic, r_closed, phi_raw, d_inv, (z1_inv, z2_inv))


def rotation_block(th: sp.Expr) -> sp.Matrix:
    """Rot_theta^{-1} of (36)-(38) acting on x: (x1,x2) and (x4,x5) rotated, x3 kept."""
    c, s_ = sp.cos(th), sp.sin(th)
    R = sp.Matrix([[c, s_], [-s_, c]])
    M = sp.zeros(5, 5)
    M[0:2, 0:2] = R
    M[2, 2] = 1
    M[3:5, 3:5] = R
    return M


def _sgnp(v: sp.Expr) -> sp.Expr:
    """sgn with sgn(0) = +1: a switching law must pick a side on the set itself."""
    return sp.Piecewise((1, v >= 0), (-1, True), evaluate=False)


Steps = list[tuple[sp.Symbol, sp.Expr]]


def r_steps(xs: sp.Matrix, inv: Inverse, newton_steps: int = 2) -> tuple[Steps, sp.Symbol]:
    """r(x) of Lemma 1 as assignments: trigonometric root of the cubic, then Newton steps.

    The closed form loses ~half the digits where its arccos argument is near 1
    (zeta -> 0); two Newton steps on the cubic restore full precision, since the
    positive root is simple except at x1 = zeta = 0, where it is 0.
    """
    a, zeta, m, q, arg = sp.symbols("a_ zeta_ m_ q_ arg_", real=True)
    steps: Steps = [
        (a, xs[0] ** 2),
        (zeta, inv.zeta.subs({x1: xs[0], x2: xs[1], x3: xs[2]})),
        (m, a**2 + zeta**2 / 3),
        (q, a * (zeta**2 - 2 * a**2)),
        (arg, sp.Max(-1, sp.Min(1, -q / (2 * m ** sp.Rational(3, 2))))),
    ]
    w_k = sp.Symbol("w0_", real=True)
    steps.append((w_k, sp.Piecewise((0, m <= 0), (2 * sp.sqrt(m) * sp.cos(sp.acos(arg) / 3) - a,
                                                  True), evaluate=False)))
    P = sp.expand(inv.cubic.subs(zeta_sym, zeta)).subs(x1**2, a)
    dP = sp.diff(P, w)
    for k in range(newton_steps):
        dPk, w_next = sp.Symbol(f"dP{k}_", real=True), sp.Symbol(f"w{k + 1}_", real=True)
        steps.append((dPk, dP.subs(w, w_k)))
        steps.append((w_next, w_k - sp.Piecewise((P.subs(w, w_k) / dPk, dPk > 0), (0, True),
                                                  evaluate=False)))
        w_k = w_next
    r_sym = sp.Symbol("r_", nonnegative=True)
    steps.append((r_sym, sp.sqrt(sp.Max(w_k, 0))))
    return steps, r_sym


def xi_steps(fig: Figure8, inv: Inverse, xs: sp.Matrix, r_x: sp.Expr) -> tuple[Steps, tuple]:
    """(r, d, phi, z1, z2) of the state xs as assignments, phi in gamma's branch.

    The branch is (gamma_c - pi, gamma_c + pi]: (-pi, pi] for gamma = 0 and
    (-2pi, 0] for gamma = pi, the range in which (44) is written.
    """
    zeta = inv.zeta.subs({x1: xs[0], x2: xs[1], x3: xs[2]})
    raw, ph, dd, zz1, zz2 = sp.symbols("phiraw_ phi_ d_ z1_ z2_", real=True)
    steps: Steps = [(raw, sp.atan2(r_x * zeta, xs[0] * (r_x**2 + 2 * xs[0] ** 2)))]
    if fig.gamma_c == 0:
        steps.append((ph, raw))
    else:
        steps.append((ph, sp.Piecewise((raw - 2 * sp.pi, raw > 0), (raw, True), evaluate=False)))
    steps.append((dd, xs[1] - (fig.x[1] - d).subs({r: r_x, phi: ph})))
    sub = {r: r_x, d: dd, phi: ph}
    steps.append((zz1, xs[3] - fig.F[1].subs(sub)))
    steps.append((zz2, xs[4] - fig.F[2].subs(sub)))
    return steps, (r_x, dd, ph, zz1, zz2)
