"""Closed forms of every phase of the switched law: its duration, end state and peak ||u||.

Each phase of the law (derive.law) holds mu (or, in Cases 1 and 4, u) constant until the
next switching set, and in xi every phase has a closed form:

- travel (Mode.TRAVEL, mu1 = 0): phi moves at mu2 = +-1 with r, d, z constant (the loop is an
  integral curve of (1), derive.dynamics), so x(t) = Rot_theta x(r, d, phi0 + mu2 t, z1, z2)
  with x(xi) from derive.transform: no integration. It ends at the next multiple of pi/2.
- every other phase has phi fixed and mu2 = 0 (or acts on u
  directly), so u is constant, and for a constant u the flow of (1) is affine in t,
  x(t) = x + t f(x, u), because Df f = 0 (checked below). The durations come from the
  derived rates: r_dot = C mu1, z2_dot = g2(xi) mu1, x4 - z1 = k r^3 at the far end of D1.

``step_program`` appends these closed forms to the law's program, so one generated function
``crosschain_step_<g>`` gives the law's decision and the whole phase it starts: the event
sequence of the closed loop is a loop over this function (crosschain._sim.hybrid).
"""

from __future__ import annotations

import sympy as sp

from derive.args import A_ALPHA, A_LAW, A_LOOP, A_MU2, A_THETA
from derive.codegen.spec import Spec
from derive.dynamics import MuDynamics
from derive.law import LAW_OUTPUTS, Mode, eps_phi, law_program, theta
from derive.model import XI, X, alpha, d, f, mu1, mu2, phi, r, u1, u2
from derive.transform import Figure8, Inverse, Steps, rotation_block

PHASE_OUTPUTS = ("tau", "x1_end", "x2_end", "x3_end", "x4_end", "x5_end", "u_peak")
STEP_OUTPUTS = LAW_OUTPUTS + PHASE_OUTPUTS
# module-level constants emitted into generated/numpy_kernels.py: name -> (value, comment)
PHASE_CONSTANTS = {"STEP_OUTPUTS": (STEP_OUTPUTS, "order of the outputs of crosschain_step_g0 / _gpi")}


def _pw(*pairs) -> sp.Piecewise:
    return sp.Piecewise(*pairs, evaluate=False)


def check_affine_flow() -> None:
    """For constant u the field f = h1 u1 + h2 u2 of (1) satisfies Df f = 0, so x(t) = x + t f(x, u)."""
    J = f.jacobian(sp.Matrix(X))
    residual = (J * f).applyfunc(sp.expand)
    if residual != sp.zeros(5, 1):
        raise ValueError(f"Df f != 0: the constant-input flow of (1) is not affine: {list(residual)}")


def far_end_cubic(fig: Figure8, side: int) -> sp.Expr:
    """k with x4 - z1 = k r^3 at the far end phi = gamma_c + side pi of D1 (checked: no d, cubic in r)."""
    F1 = sp.expand(fig.F[1].subs(phi, fig.gamma_c + side * sp.pi))
    k = sp.simplify(F1 / r**3)
    if k.has(r) or k.has(d):
        raise ValueError(f"x4 - z1 at the far end is not k r^3: {F1}")
    return k


def travel_norm2(dyn: MuDynamics) -> sp.Expr:
    """||u||^2 along a travel (mu1 = 0, mu2 = +-1), checked to be r^2 ((1 - c)/2 + 4 alpha^2 c^2), c = cos 2 phi.

    As a function of c it is convex, and c = cos 2 phi is monotone on every quarter
    [k pi/2, (k + 1) pi/2] that a travel phase covers: the peak of ||u|| over a travel
    phase is at one of its two ends.
    """
    n2 = sum(e.subs({mu1: 0, mu2: 1}) ** 2 for e in dyn.u_of_mu)  # the same for mu2 = -1
    c = sp.cos(2 * phi)
    claimed = r**2 * ((1 - c) / 2 + 4 * alpha**2 * c**2)
    if sp.simplify(sp.expand(sp.expand_trig(sp.expand(n2 - claimed)))) != 0:
        raise ValueError(f"||u||^2 along a travel is not r^2 ((1 - c)/2 + 4 alpha^2 c^2): {n2}")
    return claimed


def step_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """The law's program followed by the closed form of the phase it starts (STEP_OUTPUTS)."""
    check_affine_flow()
    steps, law = law_program(fig, inv, dyn)
    o = sp.symbols(" ".join(f"o_{k}_" for k in LAW_OUTPUTS), real=True)
    steps = list(steps) + list(zip(o, law, strict=True))
    out = dict(zip(LAW_OUTPUTS, o, strict=True))
    mode, psi, r_o, d_o, z1_o, z2_o = (out[k] for k in ("mode", "psi", "r", "d", "z1", "z2"))
    gc = fig.gamma_c
    ph, rate_r, g2, kfar, r_star, kq, target, tau, n2_end = sp.symbols(
        "ph_o_ rate_r_ g2_o_ kfar_ r_star_ kq_ target_ tau_ n2_end_", real=True)
    at = {r: r_o, d: d_o, phi: ph}
    quarter = sp.pi / 2
    # x_bar2 moves at unit speed in Case 1 (u_bar = (0, -sgn x_bar2)); rotation_block is Rot_theta^-1
    xb2 = (rotation_block(theta) * sp.Matrix(X))[1]
    k_side = {s: far_end_cubic(fig, s) for s in (1, -1)}
    n2 = travel_norm2(dyn)
    steps += [
        (ph, gc + psi),  # psi is +-pi at the far end by the law's branch, matching z1's branch
        (rate_r, sp.Abs(sp.diff(dyn.xi_dot[0], mu1).subs(at))),  # |r_dot| per |mu1| = 1
        (g2, sp.diff(dyn.xi_dot[4], mu1).subs(at)),  # z2_dot / mu1 at D2
        (kfar, _pw((k_side[1], psi > 0), (k_side[-1], True))),
        # z1 = x4_bar - k r^3 at the far end: z1 = 0 at r*^3 = r^3 + z1 / k
        (r_star, sp.cbrt(sp.Abs(r_o**3 + z1_o / kfar))),
        # the next multiple of pi/2 strictly ahead of psi in the direction mu2 (2 eps_phi beyond a set)
        (kq, psi / quarter),
        (target, _pw(((sp.floor(kq + 2 * eps_phi / quarter) + 1) * quarter, out["mu2"] > 0),
                     ((sp.ceiling(kq - 2 * eps_phi / quarter) - 1) * quarter, True))),
        (tau, _pw(
            (0, sp.Eq(mode, Mode.ORIGIN)),
            (sp.Abs(xb2), sp.Eq(mode, Mode.D_TO_ZERO)),
            (r_o / rate_r, sp.Eq(mode, Mode.R_TO_ZERO)),
            (sp.Abs(r_o - r_star) / rate_r, sp.Eq(mode, Mode.Z1_AT_FAR_END)),
            (sp.Abs(z2_o / g2), sp.Eq(mode, Mode.Z2_AT_D2)),
            (sp.Abs(target - psi), sp.Eq(mode, Mode.TRAVEL)),
            # Case 4 leaves D along gamma's radial segment, on which r = t
            (out["r_target"], sp.Eq(mode, Mode.EXIT_D)),
            (sp.Abs(out["r_target"] - r_o) / rate_r, True),
        )),
        (n2_end, n2.subs({r: r_o, phi: gc + target})),
    ]
    # travel: the loop in closed form, mapped back by Rot_theta (= rotation_block(-theta))
    xi_end = dict(zip(XI, (r_o, d_o, gc + target, z1_o, z2_o), strict=True))
    x_travel = rotation_block(-theta) * fig.x.subs(xi_end)
    # every other phase: constant u, affine flow of (1)
    x_affine = sp.Matrix(X) + tau * f.subs({u1: out["u1"], u2: out["u2"]})
    x_end = [_pw((x_travel[k], sp.Eq(mode, Mode.TRAVEL)), (x_affine[k], True)) for k in range(5)]
    u_peak = _pw((sp.sqrt(sp.Max(n2.subs({r: r_o, phi: ph}), n2_end)), sp.Eq(mode, Mode.TRAVEL)),
                 (sp.sqrt(out["u1"] ** 2 + out["u2"] ** 2), True))
    return steps, [*o, tau, *x_end, u_peak]


def _loop_polys(fig: Figure8, dyn: MuDynamics):
    """x(xi) and u(xi, (0, mu2)) along a travel (mu1 = 0) as polynomials in C = cos phi, S = sin phi
    and phi (the secular term of x4, x5), before the pre-rotation; returns (C, S, x, u)."""
    c, s = sp.symbols("cphi_ sphi_", real=True)

    def poly(e):
        return sp.expand(sp.expand(sp.expand_trig(sp.expand(e))).subs({sp.sin(phi): s, sp.cos(phi): c}))

    xb = [poly(e) for e in fig.x]
    ub = [poly(e.subs(mu1, 0)) for e in dyn.u_of_mu]
    for e in (*xb, *ub):
        if e.has(sp.sin) or e.has(sp.cos):
            raise ValueError(f"the loop is not a polynomial in sin phi, cos phi: {e}")
    return c, s, xb, ub


def _rotated(xb, ub) -> list[sp.Expr]:
    """(x, u) of the pre-rotated system back in the user's coordinates: Rot_theta, the inverse of (36)-(39)."""
    x = rotation_block(-theta) * sp.Matrix(xb)
    ct, st = sp.cos(theta), sp.sin(theta)
    return [*x, ct * ub[0] - st * ub[1], st * ub[0] + ct * ub[1]]


def _power_steps(c: sp.Symbol, s: sp.Symbol, exprs) -> tuple[Steps, dict]:
    """cos phi, sin phi and their integer powers as products (NumPy's ** n > 2 on arrays calls pow:
    ~100x a multiply); returns the steps and the map C^k -> its step symbol."""
    steps: Steps = [(c, sp.cos(phi)), (s, sp.sin(phi))]
    powers = {}
    for base, name in ((c, "cphi"), (s, "sphi")):
        top = max([1] + [int(p.exp) for e in exprs for p in sp.sympify(e).atoms(sp.Pow) if p.base == base])
        prev = base
        for k in range(2, top + 1):
            sym = sp.Symbol(f"{name}{k}_", real=True)
            steps.append((sym, base**2 if k == 2 else prev * base))
            powers[base**k] = prev = sym
    return steps, powers


def loop_program(fig: Figure8, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """x and u along a travel (mu1 = 0) as polynomials in S = sin phi and C = cos phi: the dense
    output of a travel phase needs one sin and one cos a sample instead of one per multiple angle."""
    c, s, xb, ub = _loop_polys(fig, dyn)
    steps, powers = _power_steps(c, s, [*xb, *ub])
    return steps, _rotated([e.xreplace(powers) for e in xb], [e.xreplace(powers) for e in ub])


def loop_monomials(figs, dyns) -> list[tuple[int, int, int]]:
    """The exponents (of phi, C, S) of every monomial of the travel's x and u, both gammas, sorted."""
    mons = set()
    for g in ("0", "pi"):
        c, s, xb, ub = _loop_polys(figs[g], dyns[g])
        for e in _rotated(xb, ub):
            mons |= set(sp.Poly(e, phi, c, s).monoms())
    if max(m[0] for m in mons) > 1:
        raise ValueError("the travel's x is not affine in phi")
    return sorted(mons)


def loop_coefficients(fig: Figure8, dyn: MuDynamics, mons) -> list[sp.Expr]:
    """Row-major (7, K): the coefficient of monomial k in output j (x1..x5, u1, u2) along a travel;
    basis(phi) @ coefficients.T is crosschain_loop_<g>, a phase's terms in r, d, z evaluated once."""
    c, s, xb, ub = _loop_polys(fig, dyn)
    rows = []
    for e in _rotated(xb, ub):
        p = sp.Poly(e, phi, c, s)
        extra = set(p.monoms()) - set(mons)
        if extra:
            raise ValueError(f"monomials {sorted(extra)} are not in the basis")
        rows += [sp.factor_terms(p.coeff_monomial(m)) for m in mons]
    return rows


def travel_norm_specs(figs, invs, dyns) -> list[Spec]:
    """``crosschain_travel_norm``: ||u|| along a travel, the integrand of a travel's unit-input duration.

    On a travel |phi_dot| = 1, so at ||u|| = 1 (Design.unit_input) the same quarter loop takes
    int ||u|| dphi = r int sqrt((1 - c)/2 + 4 alpha^2 c^2) dphi, c = cos 2 phi (travel_norm2,
    the same for both gamma). The integrand is smooth and positive for alpha > 0: at c = 1
    it is 2 alpha, and for alpha >= 1/4 its minimum over c is 1/2 - 1/(64 alpha^2) > 0.
    """
    g = {}
    for key, dyn in dyns.items():
        g[key] = sp.expand(travel_norm2(dyn) / r**2)
    if sp.simplify(g["0"] - g["pi"]) != 0:
        raise ValueError(f"||u|| along a travel depends on gamma: {g}")
    return [Spec("crosschain_travel_norm", [A_LOOP[0], A_LOOP[1], A_ALPHA], [r * sp.sqrt(g["0"])], (),
                 "||u||_2 along a travel phase (mu1 = 0, |mu2| = 1), both gamma: r sqrt((1 - c)/2 + "
                 "4 alpha^2 c^2), c = cos 2 phi (derived from (27), derive/phases.py travel_norm2); "
                 "the integrand of a travel's duration at ||u|| = 1.", "||u|| >= 0")]


def phase_specs(figs, invs, dyns) -> list[Spec]:
    """``crosschain_step_<g>``: the law and the closed form of the phase it starts, on the law's
    inputs (x, alpha, theta, eps_phi, eps_r, eps_z, direction, d2_point);
    ``crosschain_loop_<g>``: x and u along a travel phase (its dense output)."""
    args = A_LAW
    specs = []
    for g, k in (("0", "g0"), ("pi", "gpi")):
        prog, outs = step_program(figs[g], invs[g], dyns[g])
        specs.append(Spec(
            f"crosschain_step_{k}", args, outs, (len(outs),),
            f"The law of Section III-D and the closed form of the phase it starts, gamma = {g}: "
            "duration tau, end state, peak ||u|| over the phase.",
            "(" + ", ".join(STEP_OUTPUTS) + ")", singular=True, steps=prog))
        prog, outs = loop_program(figs[g], dyns[g])
        specs.append(Spec(
            f"crosschain_loop_{k}", [*A_LOOP, A_MU2, A_ALPHA, A_THETA], outs, (7,),
            f"State and input along a travel phase (mu1 = 0), gamma = {g}: x = Rot_theta x(xi) and "
            "u = Rot_theta u(xi, (0, mu2)), as polynomials in sin phi, cos phi.", "(x1, ..., x5, u1, u2)",
            steps=prog))
    # the same loop as (its monomials at the samples) @ (their coefficients, once a phase): LOOP_MONOMIALS
    mons = loop_monomials(figs, dyns)
    for g, k in (("0", "g0"), ("pi", "gpi")):
        coeffs = loop_coefficients(figs[g], dyns[g], mons)
        specs.append(Spec(
            f"crosschain_loop_coeffs_{k}", [*A_LOOP[1:], A_MU2, A_ALPHA, A_THETA], coeffs, (7, len(mons)),
            f"Coefficients of a travel's (x1, ..., x5, u1, u2) in its monomials, gamma = {g}: "
            f"sum_k C[j, k] phi^a_k cos(phi)^b_k sin(phi)^e_k, (a_k, b_k, e_k) = LOOP_MONOMIALS[k], is output j of "
            f"crosschain_loop_{k}.", "C (row j: output j of crosschain_loop, column k: monomial k)"))
    return specs


def loop_constants(figs, dyns) -> dict[str, tuple[tuple, str]]:
    """LOOP_MONOMIALS, emitted beside the kernels: the columns of crosschain_loop_coeffs_<g>."""
    return {"LOOP_MONOMIALS": (tuple(loop_monomials(figs, dyns)),
                               "exponents (of phi, cos phi, sin phi) of the monomial of each column of "
                               "crosschain_loop_coeffs_g0 / _gpi")}


__all__ = ["PHASE_CONSTANTS", "PHASE_OUTPUTS", "STEP_OUTPUTS", "check_affine_flow", "far_end_cubic",
           "loop_coefficients", "loop_constants", "loop_monomials", "loop_program", "phase_specs", "step_program",
           "travel_norm2", "travel_norm_specs"]
