"""The paper's algebra, equation by equation: derived against printed.

Each function returns rows of derive.paper.check.Row; derive/codegen/reports.py writes them
to generated/paper_check.json and generated/ERRATA.md.
"""

from __future__ import annotations

import sympy as sp

from derive import lie
from derive.dynamics import MuDynamics, ddot, rdot
from derive.model import U, X, f, h1, h2, mu1, phi, r, theta, x1, x2, x3, x4, x5
from derive.paper.check import Row, compare, equal, is_zero, pretty, statement
from derive.paper.printed import PRINTED, qdot2, s, zeta
from derive.transform import Figure8, Inverse, literal_loop_integrals, rotation_block, w, zeta_sym

C, S = sp.cos(phi), sp.sin(phi)


def lie_rows() -> list[Row]:
    """(2)-(5): brackets, LARC determinant, growth vector."""
    h3 = lie.lie_bracket(h1, h2, X)
    h4 = lie.lie_bracket(h1, h3, X)
    h5 = lie.lie_bracket(h2, h3, X)
    conv = "bracket [f,g] = (dg/dx) f - (df/dx) g"
    rows = [
        compare("(2)", PRINTED["(2)"], h3, conv, f"{conv}; differs from the print"),
        compare("(3)", PRINTED["(3)"], h4, conv, f"{conv}; differs from the print"),
        compare("(4)", PRINTED["(4)"], h5, conv, f"{conv}; differs from the print"),
    ]
    det = lie.larc_determinant([h1, h2, h3, h4, h5], X)
    rows.append(statement("(5)", det.is_number and det != 0, "span{h1..h5}(x) = R^5",
                          f"det[h1 h2 h3 h4 h5] = {det}",
                          "LARC: the determinant is a nonzero constant, so rank 5 everywhere"))
    growth = lie.growth_vector([h1, h2], X, depth=4)
    rows.append(statement("(5) growth", growth == (2, 3, 5), "growth vector (2, 3, 5)",
                          str(growth), "ranks of the P. Hall filtration up to depth 4"))
    return rows


def virtual_form_rows() -> list[Row]:
    """(6)-(10): virtual first-order form and the holonomy 1-forms."""
    g1, g2, g3 = PRINTED["(6)"]
    u3 = PRINTED["(7)"]
    uu1, uu2 = sp.Symbol("u1"), sp.Symbol("u2")
    lhs = (g1 * uu1 + g2 * uu2 + g3 * u3).subs({uu1: U[0], uu2: U[1]})
    rows = [statement("(6)", equal(lhs, f), pretty(PRINTED["(6)"]), pretty(f),
                      "g1 u1 + g2 u2 + g3 u3 with u3 of (7) reproduces (1)")]
    rows.append(compare("(7)", u3.subs({uu1: U[0], uu2: U[1]}), f[2], "u3 = x3_dot of (1)",
                        "differs from x3_dot of (1)"))
    coords = {"x1": x1, "x2": x2, "x3": x3}
    dx3 = (h1[2], h2[2])  # dx3 in dx1, dx2
    for eq, k in (("(8)", 2), ("(9)", 3), ("(10)", 4)):
        (ca, cb), (na, nb), area = PRINTED[eq]
        xa, xb_ = coords[na], coords[nb]
        # expand the printed 1-form in dx1, dx2 (dx3 itself from (1))
        def in_q(coef, name):
            if name == "x3":
                return (coef * dx3[0], coef * dx3[1])
            return (coef, 0) if name == "x1" else (0, coef)
        pa, pb = in_q(ca, na), in_q(cb, nb)
        form = (sp.expand(pa[0] + pb[0]), sp.expand(pa[1] + pb[1]))
        derived = (h1[k], h2[k])
        rows.append(compare(f"{eq} 1-form", form, derived,
                            f"dx{k + 1} = {pretty(ca)} d{na} + {pretty(cb)} d{nb} agrees with (1)",
                            "the 1-form differs from (1)"))
        curl = sp.diff(cb, xa) - sp.diff(ca, xb_)
        rows.append(statement(f"{eq} area", curl == area, f"d(x{k + 1}) over a closed loop = {area} x area",
                              f"{curl} x area (Stokes: d({pretty(ca)} d{na} + {pretty(cb)} d{nb}) "
                              f"= {curl} d{na}^d{nb})",
                              "the holonomy is twice the enclosed area, not once"))
    return rows


def transform_rows(fig0: Figure8, figpi: Figure8) -> list[Row]:
    """(15)-(17) and (44): closed forms and the printed integrals."""
    rows = []
    lit = literal_loop_integrals(PRINTED["(15)"])
    x3c = PRINTED["(15)"]
    names = ("(15)", "(16)", "(17)")
    closed = (x3c, PRINTED["(16)"] - sp.Symbol("z1", real=True), PRINTED["(17)"] - sp.Symbol("z2", real=True))
    path_note = "x(xi) = end point of (1) along the radial segment at phi = gamma, then the loop"
    for k, eq in enumerate(names):
        rows.append(compare(eq, closed[k], fig0.F[k], f"closed form; {path_note}",
                            f"closed form differs from {path_note}"))
        diff = sp.simplify(sp.expand_trig(lit[k] - closed[k]))
        rows.append(statement(
            f"{eq} integral", diff == 0,
            f"integral from phi = 0 of {pretty(['-x2 dx1 + x1 dx2', '-x3 dx1 + x1 dx3', '-x3 dx2 + x2 dx3'][k])}",
            pretty(lit[k]),
            "the printed integral equals the closed form" if diff == 0 else
            f"the integral from 0 differs from the closed form by {pretty(diff)}: the closed form "
            "includes the radial segment from r = 0 at phi = 0; the closed form is the transform used"))
    z1_pi = x4 - figpi.F[1]
    rows.append(compare("(44)", PRINTED["(44)"], z1_pi, f"gamma = pi: {path_note}, gamma = -pi",
                        "differs from the path construction at gamma = -pi"))
    z2_printed = PRINTED["(17)"] - sp.Symbol("z2", real=True)
    rows.append(statement(
        "(44) z2 companion", equal(z2_printed, figpi.F[2]),
        f"x5 - z2 = {pretty(z2_printed)} (unchanged (17))",
        f"x5 - z2 = {pretty(figpi.F[2])}",
        "gamma = pi also changes (17): the constant 8/5 becomes -8/5; with (17) unchanged, "
        "z2_dot = (48/5) alpha^2 r^2 mu1 at phi = -pi, so Case 2 (r -> 0) would leave z = 0"))
    return rows


def inverse_rows(fig: Figure8, inv: Inverse) -> list[Row]:
    """Lemma 1, (20)-(25)."""
    rows = []
    on = dict(zip((x1, x2, x3, x4, x5), fig.x, strict=True))
    cubic_s = inv.cubic.subs({w: s**2, zeta_sym: zeta})
    rows.append(compare("(21)", PRINTED["(21)"], cubic_s,
                        "eliminating phi from x1 = rC, zeta = r^2 S (1 + 2C^2) by S^2 + C^2 = 1",
                        "differs from the elimination"))
    on_loop = sp.simplify(sp.expand_trig(PRINTED["(21)"].subs(s, r).subs(on)))
    coeffs = sp.Poly(inv.cubic, w).all_coeffs()
    rows.append(statement(
        "(21) root", on_loop == 0 and [sp.sign(sp.sympify(c).subs({x1: 1, zeta_sym: 1})) for c in coeffs]
        == [1, 1, -1, -1],
        "r is the only positive root of P", f"P(r) on the loop = {on_loop}; signs of the cubic in "
        "w = s^2: (+, +, -, -)",
        "Descartes: one sign change, so exactly one positive root w = r^2 when (x1, zeta) != 0"))
    sin_arg = (zeta / (r**2 + 2 * x1**2)).subs(on)
    cos_arg = (x1 / r).subs(on)
    ok22 = is_zero(sin_arg - S) and is_zero(cos_arg - C)
    rows.append(statement("(22)", ok22, pretty(PRINTED["(22)"]),
                          "atan2(sin(phi), cos(phi)) on the loop",
                          "arctan(x, y) read as atan2(y, x): the first argument is cos(phi), the "
                          "second sin(phi); (34) uses the same convention"))
    rows.append(compare("(23)", PRINTED["(23)"], inv.d, "d from (14)", "differs from (14)"))
    rows.append(compare("(24)", PRINTED["(24)"], inv.z[0], "z1 = x4 - (x4 - z1 of (16))",
                        "differs from (16)"))
    rows.append(compare("(25)", PRINTED["(25)"], inv.z[1].subs(r, r),
                        "z2 from (17)",
                        "the last term has the wrong sign: (17) gives z2 = x5 - alpha^2 r^3(...) "
                        "- d (2 x3 + d x1)"))
    # (20) and Lemma 1 item 2: r = 0 exactly on x1 = x3 = 0; there x4 = z1, x5 = z2
    at_r0 = [sp.simplify(e.subs(r, 0)) for e in fig.x]
    ok20 = at_r0[0] == 0 and at_r0[2] == 0 and at_r0[3] == sp.Symbol("z1", real=True)
    rows.append(statement("(20)", ok20, "D = {x1^2 + x3^2 = 0, x4^2 + x5^2 != 0}",
                          f"x(r = 0) = {pretty(at_r0)}",
                          "r = 0 iff x1 = x3 = 0; then z = (x4, x5), so z = 0 is possible only off D "
                          "(Lemma 1, item 2 holds)"))
    rows.append(statement(
        "III-C singular set", False, "discontinuous when x1^2 = x2^2 = 0",
        f"det dx/dxi = {pretty(fig.det_jacobian)}, zero iff r = 0, i.e. x1 = x3 = 0",
        "the transform is singular on x1^2 + x3^2 = 0 (r = 0); 2C^4 - C^2 + 2 >= 15/8 > 0. "
        "After the pre-rotation x1 != 0 unless x1 = x2 = 0, hence the paper's final statement"))
    return rows


def dynamics_rows(fig0: Figure8, dyn0: MuDynamics, figpi: Figure8, dynpi: MuDynamics) -> list[Row]:
    """Lemma 2, (26)-(33), and Lemma 3, (40)-(42), on every branch point of both gammas."""
    rows = []
    labels = ("r", "d", "phi", "z1", "z2")
    for k, name in enumerate(labels):
        rows.append(compare(f"(26) {name}_dot", PRINTED["(26)"][k], dyn0.xi_dot[k],
                            "chain rule of (1) through (13)-(17)",
                            "chain rule of (1) through (13)-(17) gives the derived expression"
                            + ("; z1 does not depend on mu2 (z is constant along loops)"
                               if name == "z1" else "")))
    for k in range(2):
        rows.append(compare(f"(27) u{k + 1}", PRINTED["(27)"][k], dyn0.u_of_mu[k],
                            "(28)-(29) with (32)", "differs from (28)-(29) with (32)"))
    chain = dyn0.x_dot_chain
    on = dict(zip((x1, x2, x3), fig0.x[0:3], strict=True))
    rows.append(compare("(28)", PRINTED["(28)"], chain[0], "d/dt of (13)", "differs from d/dt (13)"))
    p29 = PRINTED["(29)"]
    if not equal(p29.subs(qdot2, ddot), chain[1]):
        raise ValueError("(29) differs from d/dt (14) by more than the q2_dot typo")
    rows.append(compare("(29)", p29, chain[1], "d/dt of (14)",
                        "the last term is d_dot, printed as q2_dot (typo)"))
    rows.append(compare("(30)", PRINTED["(30)"].subs(on), chain[2], "d/dt of (15)",
                        "differs from d/dt (15)"))
    dd = sp.solve(dyn0.ddot_constraint, ddot)[0]
    for eq in ("(31a)", "(31)"):
        lhs, rhs = PRINTED[eq]
        rel = sp.expand((lhs - rhs).subs(on).subs(ddot, dd))
        rows.append(statement(eq, is_zero(rel), f"{pretty(lhs)} = {pretty(rhs)}",
                              f"d_dot = {pretty(dd)}", "x3 row of (1) in the new coordinates"))
    rows.append(compare("(32)", PRINTED["(32)"], dyn0.xi_dot[0:3, 0], "definition of mu",
                        "differs"))
    g1 = sp.diff(dyn0.xi_dot[3], mu1)
    first = PRINTED["(33) z1 first line"].subs(on)
    rows.append(compare("(33) z1 first line", first, (g1 / C) * rdot,
                        "z1_dot in r_dot", "z1_dot = (derived) r_dot"))
    first2 = PRINTED["(33) z2 first line"].subs(on)
    rows.append(compare("(33) z2 first line", first2, dyn0.xi_dot[4], "z2_dot",
                        "differs from the derived z2_dot"))
    # Lemma 3 on every point of D1, D2 and for mu1 = 0
    for key, fig, dyn in (("gamma=0", fig0, dyn0), ("gamma=pi", figpi, dynpi)):
        gc = fig.gamma_c
        for eq, pts in (("(40)", (gc, gc + sp.pi, gc - sp.pi)), ("(41)", (gc + sp.pi / 2, gc - sp.pi / 2))):
            for p in pts:
                der = sp.Matrix([sp.simplify(e.subs(phi, p)) for e in dyn.xi_dot])
                pr = sp.Matrix([sp.simplify(e.subs(phi, p)) for e in PRINTED[eq]])
                order = ("r_dot", "d_dot", "phi_dot", "z1_dot", "z2_dot")
                bad = [order[i] for i in range(5) if not is_zero(der[i] - pr[i])]
                rows.append(statement(
                    f"{eq} phi={sp.sstr(p)} ({key})", not bad, pretty(pr), pretty(der),
                    "holds" if not bad else "wrong: " + ", ".join(bad)
                    + "; the law takes its signs from the derived row"))
        der = sp.Matrix([sp.simplify(e.subs(mu1, 0)) for e in dyn.xi_dot])
        bad = [i for i in range(5) if not is_zero(der[i] - PRINTED["(42)"][i])]
        rows.append(statement(f"(42) ({key})", not bad, pretty(PRINTED["(42)"]), pretty(der),
                              "holds" if not bad else
                              "z1_dot = 0 when mu1 = 0: z is invariant along every loop"))
    return rows


def rotation_rows() -> list[Row]:
    """(34)-(39): pre-rotation angle and invariance of (1)."""
    rho = sp.Symbol("rho", positive=True)
    c, sn = x1 / rho, x2 / rho  # cos, sin of theta = atan2(x2, x1), rho = |(x1, x2)|
    R2 = sp.Matrix([[c, sn], [-sn, c]])
    q = R2 * sp.Matrix([x1, x2])
    ok34 = is_zero(q[1]) and is_zero((q[0] - rho).subs(rho, sp.sqrt(x1**2 + x2**2)))
    rows = [statement("(34)", ok34, pretty(PRINTED["(34)"]),
                      "Rot_theta^-1 (x1, x2) = (|q|, 0)", "theta = atan2(x2, x1)")]
    M = rotation_block(theta)
    xb = M * sp.Matrix(X)
    ub = sp.Matrix([[sp.cos(theta), sp.sin(theta)], [-sp.sin(theta), sp.cos(theta)]]) * sp.Matrix(U)
    f_bar = f.subs(dict(zip(X, xb, strict=True)), simultaneous=True).subs(
        dict(zip(U, ub, strict=True)), simultaneous=True)
    ok = all(is_zero(e) for e in (M * f - f_bar))
    rows.append(statement("(35)-(39)", ok, "d/dt x_bar = h1(x_bar) u1_bar + h2(x_bar) u2_bar",
                          "Rot^-1 f(x, u) - f(Rot^-1 x, Rot^-1 u) = 0",
                          "(x4_dot, x5_dot) = -x3 u + q (q x u): rotation-equivariant"))
    return rows


def law_rows(dyn0: MuDynamics) -> list[Row]:
    """Section III-D: the printed rules against the derived dynamics."""
    g = [sp.diff(e, mu1) for e in dyn0.xi_dot]
    at = {p: [sp.simplify(e.subs(phi, p)) for e in g] for p in (0, sp.pi, -sp.pi, sp.pi / 2)}
    rows = [
        statement("III-D Case 3, D1", False, "phi in D1, z1 != 0: mu1 = -sgn(z1)",
                  f"z1_dot/mu1 = {pretty(at[0][3])} at phi = gamma = 0, "
                  f"{pretty(at[sp.pi][3])} at pi, {pretty(at[-sp.pi][3])} at -pi",
                  "z1 moves only at the far end of D1, with sign -sgn(z1 * z1_dot/mu1); "
                  "the branch there is b = sgn(x4) (the only side where z1 = 0 is reachable)"),
        statement("III-D Case 3, D2", at[sp.pi / 2][4].could_extract_minus_sign(),
                  "phi in D2, z2 != 0: mu1 = sgn(z2)", f"z2_dot/mu1 = {pretty(at[sp.pi / 2][4])}",
                  "z2_dot/mu1 < 0 at both points of D2, so mu1 = sgn(z2) is right"),
        statement("(50)", False, "mu1 = 0; mu2 = -sgn(phi - gamma) if z1 = 0, sgn(phi - gamma) else",
                  "at phi = gamma with z1 = 0, z2 != 0 both inputs vanish: the state stops",
                  "the law must travel to D2 when z1 = 0 and z2 != 0, and break sgn(0) ties"),
        statement("III-D Case 2", at[0][3] == 0 and at[0][4] == 0 and at[0][1] == 0,
                  "mu1 = -sgn(C), mu2 = 0", f"at phi = gamma: (r,d,z1,z2)_dot/mu1 = "
                  f"{pretty([at[0][0], at[0][1], at[0][3], at[0][4]])}",
                  "only r moves at phi = gamma, so sigma2 is kept while r -> 0"),
        statement("III-D Case 1", False, "mu1 = -sgn(d), mu2 = 0",
                  f"at r = 0, phi = gamma: d_dot/mu1 = {pretty(at[0][1])}; (27) gives u = (mu1, 0)",
                  "d cannot be moved by mu at phi = gamma; realise Case 1 as u = (0, -sgn(x2)) "
                  "in the original inputs"),
    ]
    return rows


def law_rows_gamma_pi(dynpi: MuDynamics) -> list[Row]:
    """Section III-D for gamma = pi: the same rules at phi = -pi (gamma), 0 and -2 pi (far ends), -pi/2 (D2)."""
    g = [sp.diff(e, mu1) for e in dynpi.xi_dot]
    at = {p: [sp.simplify(e.subs(phi, p)) for e in g] for p in (-sp.pi, 0, -2 * sp.pi, -sp.pi / 2)}
    return [
        statement("III-D Case 3, D1 (gamma=pi)", False, "phi in D1, z1 != 0: mu1 = -sgn(z1)",
                  f"z1_dot/mu1 = {pretty(at[-sp.pi][3])} at phi = gamma = -pi, "
                  f"{pretty(at[0][3])} at 0, {pretty(at[-2 * sp.pi][3])} at -2pi",
                  "as for gamma = 0: z1 moves only at the far end, with the sign of the branch"),
        statement("III-D Case 3, D2 (gamma=pi)", at[-sp.pi / 2][4].could_extract_minus_sign(),
                  "phi in D2, z2 != 0: mu1 = sgn(z2)", f"z2_dot/mu1 = {pretty(at[-sp.pi / 2][4])}",
                  "z2_dot/mu1 < 0 on D2 for gamma = pi too, so mu1 = sgn(z2) is right"),
        statement("III-D Case 2 (gamma=pi)", at[-sp.pi][3] == 0 and at[-sp.pi][4] == 0 and at[-sp.pi][1] == 0,
                  "mu1 = -sgn(C), mu2 = 0", f"at phi = -pi: (r,d,z1,z2)_dot/mu1 = "
                  f"{pretty([at[-sp.pi][0], at[-sp.pi][1], at[-sp.pi][3], at[-sp.pi][4]])}",
                  "only r moves at phi = gamma, given the z2 companion of (44) (8/5 -> -8/5)"),
    ]
