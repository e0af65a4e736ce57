"""The unit-input law's closing travel: what a held travel drifts z by, and the hold that ends it on z = 0.

A travel sample holds u = B(phi + h/2) (0, h / dt) of (27) over dt (the mid-sample phi, h the angle a
sample), and (1) under a held input is affine in time (hold_flow): the sample ends off the loop by
c(r, d, phi) h^3 in z (the h and h^2 terms cancel, which travel_drift checks). Summed over the travel
onto gamma that follows the z2 phase, this is what the cycle would leave in z (Case 2 and Case 1 end on
(0, z1, z2) from phi = gamma): the hold aims at z + the drift still to come, with its one mu1 moving z by
(g1, g2) mu1 dt a sample, and plans mu1 = g^T lambda over the rest of the travel (the least mu1 that
ends both z on 0: lambda = -G^-1 (z + D), G the travel's remaining Gramian of g), both integrals by
Gauss-Legendre quadrature over the remaining angle.
"""

from __future__ import annotations

import sympy as sp
from sympy.integrals.quadrature import gauss_legendre

from derive.digital._base import H_UNIT, _clip, _pw, dt
from derive.dynamics import MuDynamics
from derive.model import X, d, h1, h2, mu1, mu2, phi, r
from derive.transform import Figure8

N_QUAD = 4  # Gauss-Legendre nodes over the remaining angle: the integrands are smooth on a quarter loop
KAPPA = sp.Rational(1, 100)  # G's determinant over the product of its diagonal below which z1 alone is held
N_ORDER = 4  # the drift through h^4: at h = 0.01 the h^3 term alone is 3 % off z2, through h^4 1.2 % (h^5 adds < 0.1 %)


def _is_zero(e: sp.Expr) -> bool:
    """A trigonometric polynomial in phi is 0 (exactly: as a Laurent polynomial in exp(i phi))."""
    return sp.expand(e.rewrite(sp.exp)) == 0


def travel_drift(fig: Figure8, dyn: MuDynamics) -> tuple[tuple[sp.Expr, sp.Expr], ...]:
    """((c1, c2) of h^3, (c1, c2) of h^4): a travel sample of angle h (signed) from the loop at (r, d, phi)
    ends at z + c3 h^3 + c4 h^4 + O(h^5); the h and h^2 terms cancel (checked)."""
    h = sp.Symbol("h_", real=True)
    xs = list(fig.x)
    v = [h * sp.diff(e, mu2).subs(phi, phi + h / 2) for e in dyn.u_of_mu]  # u dt of the sample
    on = dict(zip(X, xs, strict=True))
    flow = [xs[i] + (h1[i] * v[0] + h2[i] * v[1]).subs(on, simultaneous=True) for i in range(5)]
    gap = [flow[i] - xs[i].subs(phi, phi + h) for i in range(5)]
    taylor = [[sp.expand(sp.diff(e, h, n).subs(h, 0) / sp.factorial(n)) for e in gap] for n in range(1, N_ORDER + 1)]
    if not all(_is_zero(e) for e in (*taylor[0], *taylor[1])):
        raise ValueError("a travel sample is off the loop at order h or h^2")
    # off the loop by dx: (r, d, phi) from x1..x3 (the transform's first rows), z from x4, x5 - F
    a = fig.jacobian[0:3, 0:3]
    adj = a.adjugate()
    grads = [sp.Matrix([[sp.diff(fig.F[1 + j], s) for s in (r, d, phi)]]) for j in range(2)]
    out = []
    for dx in taylor[2:]:
        dq = adj * sp.Matrix(dx[0:3])
        out.append(tuple(_trig_reduced(dx[3 + j] - (grads[j] * dq)[0] / fig.det_jacobian) for j in range(2)))
    return tuple(out)


def _trig_reduced(e: sp.Expr) -> sp.Expr:
    """e, a rational function of sin(phi), cos(phi), phi, in its reduced form: the numerator modulo
    sin^2 + cos^2 = 1, expanded (d cancels from the drift): 6-15x fewer operations a quadrature node."""
    s, c = sp.symbols("s_ c_", real=True)
    num, den = sp.fraction(sp.together(sp.expand_trig(e).xreplace({sp.sin(phi): s, sp.cos(phi): c})))
    gens = (s, c, *sorted(num.free_symbols - {s, c}, key=str))
    num = sp.reduced(sp.expand(num), [s**2 + c**2 - 1], *gens, order="lex")[1]
    return (sp.factor_terms(num) / sp.factor_terms(den)).xreplace({s: sp.sin(phi), c: sp.cos(phi)})


def _at_node(e: sp.Expr, node: tuple, wrt: sp.Symbol) -> sp.Expr:
    """e (of r, d, sin(phi), cos(phi), phi) at a quadrature node (at: {r, d} measured; s, c, p: the node's
    sin, cos and angle): its monomial factor times its polynomial part by Horner in wrt."""
    at, s, c, p = node
    e = e.subs(at, simultaneous=True).xreplace({sp.sin(phi): s, sp.cos(phi): c}).xreplace({phi: p})
    scale, poly = sp.factor_terms(sp.expand(e)).as_independent(s, c, p, as_Add=False)
    return scale * sp.horner(poly, wrt=wrt)


def _per_denominator(exprs) -> tuple[sp.Expr, list[sp.Expr]]:
    """The common denominator q(phi) of exprs (each num / (k q)) and each num / k: a node divides once."""
    parts = [sp.fraction(e) for e in exprs]
    split = [den.as_content_primitive() for _, den in parts]
    if len({q for _, q in split}) != 1:
        raise ValueError("the travel drift's terms do not share one denominator")
    return split[0][1], [num / k for (num, _), (k, _) in zip(parts, split, strict=True)]


def closing_hold(fig: Figure8, dyn: MuDynamics, on, at: dict, phi_now, rem, sign, z_now, band,
                 g_now) -> tuple[list, sp.Expr]:
    """The steps (0 unless on) and mu1 of the closing travel's hold: (z1, z2) on 0 where the travel ends.

    at: {r, d} measured; rem: the angle left (>= 0) in the direction sign; z_now: the measured z;
    band: the dead band of z's noise; g_now: (g1, g2) = z_dot / mu1 at phi_now.
    """
    c3, c4 = travel_drift(fig, dyn)
    q, (n31, n32, n41, n42) = _per_denominator((*c3, *c4))
    g = [sp.diff(dyn.xi_dot[3 + j], mu1) for j in range(2)]
    u_travel = [sp.diff(e, mu2) for e in dyn.u_of_mu]
    n_u = sp.sqrt(u_travel[0] ** 2 + u_travel[1] ** 2)  # ||u|| at mu2 = 1: the unit-input law's h is dt / n_u
    nodes, weights = gauss_legendre(N_QUAD, 20)
    rm = sp.Symbol("clrem_", real=True)
    steps, drift, gram = [(rm, _pw((rem, on), (0, True)))], [0, 0], [0, 0, 0]
    for j, (x_j, w_j) in enumerate(zip(nodes, weights, strict=True)):
        # a node's angle, sin, cos, sample angle, g, weight over h and 1/q once, for the five sums below
        p_j, s_j, c_j, h_j, g1_j, g2_j, wh_j, iq_j = sp.symbols(
            f"clp{j}_ cls{j}_ clc{j}_ clh{j}_ clga{j}_ clgb{j}_ clw{j}_ cliq{j}_", real=True)
        node = (at, s_j, c_j, p_j)
        steps += [(p_j, _pw((phi_now + sign * rm * (1 + x_j) / 2, on), (0, True))),
                  (s_j, _pw((sp.sin(p_j), on), (0, True))), (c_j, _pw((sp.cos(p_j), on), (0, True))),
                  # the sample's angle there, and no more than what is left: the sample that lands is one
                  # sample (of mu1 over a whole dt, of drift c h^3 over its own angle) however short its travel
                  # (H_UNIT when off: the vectorised backends evaluate dt / h_j on every row)
                  (h_j, _pw((sp.Min(dt / sp.sqrt(_at_node(n_u**2, node, s_j)), H_UNIT, rm), on), (H_UNIT, True))),
                  (wh_j, _pw((w_j * dt / h_j, on), (0, True))),
                  (iq_j, _pw((1 / _at_node(q, node, c_j), on), (0, True))),
                  (g1_j, _pw((_at_node(g[0], node, s_j), on), (0, True))),
                  (g2_j, _pw((_at_node(g[1], node, s_j), on), (0, True)))]
        gj = (g1_j, g2_j)
        for i, (n3, n4) in enumerate(((n31, n41), (n32, n42))):
            drift[i] += w_j * iq_j * h_j**2 * (sign * _at_node(n3, node, c_j) + h_j * _at_node(n4, node, c_j))
        for k, (i, j2) in enumerate(((0, 0), (0, 1), (1, 1))):
            gram[k] += wh_j * gj[i] * gj[j2]
    gm = sp.symbols("clg11_ clg12_ clg22_", real=True)
    zp, e = sp.symbols("clz1_ clz2_", real=True), sp.symbols("cle1_ cle2_", real=True)
    det, mu = sp.symbols("cldet_ clmu_", real=True)
    steps += [
        *[(gm[k], _pw((rm / 2 * gram[k], on), (0, True))) for k in range(3)],
        # what the cycle would leave: z now and the drift still to come, beyond the noise
        *[(zp[i], _pw((z_now[i] + rm / 2 * drift[i], on), (0, True))) for i in range(2)],
        *[(e[i], zp[i] - _clip(zp[i], -band, band)) for i in range(2)],
        (det, gm[0] * gm[2] - gm[1] ** 2),
        # mu1 = g^T lambda, lambda = -G^-1 e; where G no longer tells z2 from z1 (g2 -> 0 at gamma: their
        # directions over the rest of the travel within asin(sqrt(KAPPA)) of each other), z1 alone
        (mu, _pw((-(g_now[0] * (gm[2] * e[0] - gm[1] * e[1]) + g_now[1] * (gm[0] * e[1] - gm[1] * e[0])) / det,
                  on & (det > KAPPA * gm[0] * gm[2])),
                 (-g_now[0] * e[0] / gm[0], on & (gm[0] > 0)), (0, True))),
    ]
    return steps, mu
