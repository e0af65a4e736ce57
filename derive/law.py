"""The switched state feedback of Section III-D, rebuilt on the derived dynamics.

The law is written once, symbolically, as a function of the state x of (1),
and emitted to NumPy, CasADi and C. Each switching rule takes its sign from
the derived mu-dynamics (derive.dynamics), never from the printed Lemma 3:

- z1 moves only at the far end of D1 (phi = gamma +- pi), where
  z1_dot = -+(9 pi/2) alpha r^2 mu1 (printed (40): 3/2 alpha r^2 mu1 on all of D1).
  At phi = gamma, mu1 moves r alone, which is why Case 2 keeps z = 0.
- The far end is reached from either side of the branch cut; the law uses
  the branch b = sgn(x4): only there is z1 = x4 - b (3 pi/2) alpha r^3 = 0
  reachable by moving r (the "twisted loop": the other side needs r^3 < 0).
- z2 moves at D2 by z2_dot = -(16/3) alpha^2 r^2 mu1 (printed: alpha r^2).
- Case 1 and Case 4 are realised in the original inputs: at r = 0 the
  coordinates are singular and (27) cannot produce u2.

- Free design choices the paper leaves open are made by a static cost: which
  end of D1 to steer z1 at (the nearer one, as in Section IV, or the one where
  the half loop adds to |x4| so that r* >= r), and whether to first enlarge a
  loop that is too small for z2 (at phi = gamma only r moves, so this is free).
  Each option's time is estimated from the derived rates; the cheapest is taken.
- Two plan inputs override the cost (0 keeps it): ``direction`` = +-1 travels
  to the far end of D1 at psi = +-pi (the direction of travel on the loop), and
  ``d2_point`` = +-1 steers z2 at psi = +-pi/2 only (which point of D2; its
  side sets the sign of d_dot there, hence the offset d that Case 1 removes).
  Each forced plan is a static rule too: it is the same at every state of its
  own trajectory, so the closed loop still switches finitely often.

The modes (``mode`` output) and the paper's cases (``case``) are the rows of
MODE_TABLE; the law is written in five stages (:func:`switched_law`): the
coordinates, the switching sets, the plan cost, the decision, the inputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import sympy as sp

from derive.dynamics import MuDynamics
from derive.model import X, d, mu1, mu2, phi, r
from derive.transform import Figure8, Inverse, Steps, _sgnp, r_steps, rotation_block, xi_steps

eps_phi, eps_r, eps_z = sp.symbols("eps_phi eps_r eps_z", positive=True)
# the unit roundoff of double precision, and the largest angle tolerance the rounding floor may ask for
UNIT_ROUNDOFF = sp.Float(2.0**-53, 17)
PHI_TOL_CAP = sp.Float(1e-6, 17)  # rad: a state whose phi is not resolved to 1e-6 is treated as at the set
theta = sp.Symbol("theta", real=True)
# plan inputs in {-1, 0, +1}; 0 leaves the choice to the law's cost
direction, d2_point = sp.symbols("direction d2_point", real=True)

LAW_OUTPUTS = ("case", "mode", "mu1", "mu2", "u1", "u2", "psi", "r", "d", "z1", "z2", "branch",
               "r_target")
# The law's modes, one row each: (value, name, case of Section III-D, event on entering the
# mode, event on leaving it ("": none), short label). The event of a mode change old -> new is
# old's leaving event when it has one (what old achieved), else new's entering event (what was
# reached). The runtime builds crosschain.Mode from this table; nothing else lists the modes.
MODE_TABLE = (
    (0, "ORIGIN", 0, "origin reached", "", "origin"),
    (1, "D_TO_ZERO", 1, "r = 0 (sigma1)", "", "d -> 0"),
    (2, "R_TO_ZERO", 2, "phi = gamma (sigma2)", "", "r -> 0"),
    (3, "Z1_AT_FAR_END", 3, "far end of D1 reached", "z1 = 0", "z1 -> 0 at the far end of D1"),
    (4, "Z2_AT_D2", 3, "D2 reached", "z2 = 0", "z2 -> 0 at D2"),
    (5, "TRAVEL", 3, "travel", "", "travel along the loop"),
    (6, "EXIT_D", 4, "entered D", "left D", "exit from D"),
    (7, "ENLARGE_R", 3, "phi = gamma (loop too small)", "loop enlarged", "enlarge r at phi = gamma"),
)
Mode = IntEnum("Mode", [(row[1], row[0]) for row in MODE_TABLE])  # the modes by name, as the law uses them
MODE_CASE = tuple(row[2] for row in MODE_TABLE)
# the switching-set rates of the law, in the order of crosschain_rates_<g0|gpi>
RATE_NAMES = ("x4_far_per_r3", "z1_far", "z2_far", "z2_d2", "d_d2", "c_far_plus", "c_far_minus")
# the law's plan cost, in the order of crosschain_plan_cost_<g0|gpi> (the intermediate steps
# of crosschain_law that choose the plan: derive/law.py law_program)
PLAN_COST_NAMES = ("cost_near", "cost_consistent", "cost_grow", "choice", "r_near", "r_consistent", "r_grow",
                   "cost_d2", "cost_grow_d2", "grow2")
# module-level constants emitted into generated/numpy_kernels.py: name -> (value, comment)
LAW_CONSTANTS = {
    "LAW_OUTPUTS": (LAW_OUTPUTS, "order of the outputs of crosschain_law_g0 / _gpi"),
    "MODE_CASE": (MODE_CASE, "the paper's case (0-4) of each mode of the law"),
    "MODE_TABLE": (MODE_TABLE, "the law's modes: (value, name, case, event on entering, event on leaving, label)"),
    "RATE_NAMES": (RATE_NAMES, "order of the outputs of crosschain_rates_g0 / _gpi"),
    "PLAN_COST_NAMES": (PLAN_COST_NAMES, "order of the outputs of crosschain_plan_cost_g0 / _gpi"),
}


def _pw(*pairs) -> sp.Piecewise:
    return sp.Piecewise(*pairs, evaluate=False)


def _mu1_sensitivity(dyn: MuDynamics) -> list[sp.Expr]:
    """d xi_dot / d mu1 from the derived dynamics ((26), corrected)."""
    return [sp.diff(e, mu1) for e in dyn.xi_dot]


def switching_rates(fig: Figure8, dyn: MuDynamics) -> dict[str, sp.Expr]:
    """The derived rates at the switching sets, functions of alpha only (RATE_NAMES).

    Per unit r^3, r^2 or r^0 as the dilation of (1) says, at unit |mu1|:
    ``x4_far_per_r3`` |x4 - z1| = k4 r^3 at the far end of D1 (16); ``z1_far`` |z1_dot| and
    ``z2_far`` |z2_dot| there (per r^2); ``z2_d2`` |z2_dot| at D2 (per r^2); ``d_d2`` |d_dot|
    at D2; ``c_far_plus``/``c_far_minus``: dz2/dr = c_s r^2 at the far end of side s = +-1
    (signed, divided by 3: dz2 = c_s (r*^3 - r^3)).
    """
    g = _mu1_sensitivity(dyn)
    gc = fig.gamma_c
    out = {
        "x4_far_per_r3": sp.Abs(fig.F[1].subs({r: 1, phi: gc + sp.pi})),
        "z1_far": sp.Abs(sp.simplify(g[3].subs({r: 1, phi: gc + sp.pi}))),
        "z2_far": sp.Abs(sp.simplify(g[4].subs({r: 1, phi: gc + sp.pi}))),
        "z2_d2": sp.Abs(g[4].subs({r: 1, phi: gc + sp.pi / 2})),
        "d_d2": sp.Abs(sp.simplify(g[1].subs({r: 1, phi: gc + sp.pi / 2}))),
    }
    for side, key in ((1, "c_far_plus"), (-1, "c_far_minus")):
        out[key] = sp.simplify((g[4] / sp.cos(phi)).subs({r: 1, phi: gc + side * sp.pi}) / 3)
    return out


@dataclass(frozen=True)
class LawCoordinates:
    """Stage 1: the pre-rotated state x_bar = Rot_theta^-1 x (36)-(38) and its figure-8 coordinates (Lemma 1)."""

    steps: Steps
    xb: tuple[sp.Symbol, ...]
    r: sp.Expr
    d: sp.Expr
    phi: sp.Expr
    z1: sp.Expr
    z2: sp.Expr


@dataclass(frozen=True)
class SwitchingSets:
    """Stage 2: where the state is, as conditions: the sets of Section III-D within the tolerances.

    psi = phi - gamma_c (assigned by the plan stage) and z1_eff, the z1 that the far end would
    leave (assigned by the decision), are the step symbols the conditions read.
    """

    steps: Steps  # the angle tolerance in force (eps_phi, or the rounding of phi(x) where that is larger)
    psi: sp.Symbol
    z1_eff: sp.Symbol
    far: sp.Basic  # the far end of D1
    at_d2: sp.Basic  # a point of D2 (the forced one when d2_point != 0)
    at_gamma: sp.Basic  # phi = gamma
    z1_ok: sp.Basic
    z2_ok: sp.Basic
    r_small: sp.Basic  # r = 0
    x2_ok: sp.Basic  # d = 0 where r = 0 (Case 1 done)


@dataclass(frozen=True)
class PlanChoice:
    """Stage 3: the plan cost, each option's time estimated from the derived rates, and the choice."""

    steps: Steps
    s_near: sp.Symbol  # the nearer end of D1 (or the forced direction)
    s_con: sp.Symbol  # the end where the half loop adds to |x4|
    rg: sp.Symbol  # the loop size z2 needs
    choice: sp.Symbol  # 0 near, 1 consistent, 2 grow the loop first
    grow2: sp.Symbol  # 1: enlarge the loop before steering z2
    costs: tuple[sp.Symbol, ...]  # the outputs of crosschain_plan_cost_<g>, in PLAN_COST_NAMES order


@dataclass(frozen=True)
class Decision:
    """Stage 4: the branch of the far end, the mode and the new inputs mu (27) the law applies."""

    steps: Steps
    branch: sp.Symbol
    mode: sp.Symbol
    mu1: sp.Symbol
    mu2: sp.Symbol


@dataclass(frozen=True)
class SwitchedLaw:
    """The static law at state X for one gamma, stage by stage; steps and outputs (LAW_OUTPUTS) are its program."""

    coordinates: LawCoordinates
    sets: SwitchingSets
    plan: PlanChoice
    decision: Decision
    steps: Steps
    outputs: list[sp.Expr]


def _coordinates(fig: Figure8, inv: Inverse) -> LawCoordinates:
    xb = sp.symbols("xb1:6", real=True)
    steps: Steps = list(zip(xb, rotation_block(theta) * sp.Matrix(X), strict=True))  # (36)-(38)
    st, r_x = r_steps(sp.Matrix(xb), inv)
    steps += st
    st, (r_x, d_x, ph, z1_x, z2_x) = xi_steps(fig, inv, sp.Matrix(xb), r_x)
    return LawCoordinates([*steps, *st], xb, r_x, d_x, ph, z1_x, z2_x)


def _phi_tolerance(fig: Figure8, c: LawCoordinates) -> tuple[Steps, sp.Symbol]:
    """The angle tolerance in force: eps_phi, raised to the rounding of phi(x) where that is larger.

    A state on a set (a travel's closed-form end) is stored in double precision; phi recomputed
    from it moves by sum_j |dphi/dxb_j| dxb_j, with dxb1, dxb2 ~ u (|x1| + |x2|) (the rotation
    (36)) and dxb3 ~ u (|x3| + |xb1 xb2|) (the cancellation in zeta, (21)). Below that a test
    |psi| <= eps_phi is decided by rounding and the law chatters between the two sides of the
    set. dphi/dxb is the phi row of J^-1, J = d(x1, x2, x3)/d(r, d, phi) of (13)-(15), as
    cofactors over |det J|, so that det J = 0 (r = 0) gives PHI_TOL_CAP instead of 0/0. The
    factor 2 covers the rounding of the arithmetic inside the inverse transform (first order).
    """
    J = sp.Matrix(fig.x[:3]).jacobian(sp.Matrix([r, d, phi]))
    cof = [sp.trigsimp(c) for c in J.adjugate()[2, :]]
    det = sp.trigsimp(J.det())
    xb, at = c.xb, {r: c.r, d: c.d, phi: c.phi}
    num, den, tol = sp.symbols("phinum_ phiden_ epsphi_", real=True)
    mag = (sp.Abs(X[0]) + sp.Abs(X[1]), sp.Abs(X[0]) + sp.Abs(X[1]), sp.Abs(xb[2]) + sp.Abs(xb[0] * xb[1]))
    steps: Steps = [
        (num, 2 * UNIT_ROUNDOFF * sum(sp.Abs(c.subs(at)) * m for c, m in zip(cof, mag, strict=True))),
        (den, sp.Abs(det.subs(at))),
        (tol, sp.Piecewise((eps_phi, num <= eps_phi * den), (PHI_TOL_CAP, num >= PHI_TOL_CAP * den),
                           (num / den, True))),
    ]
    return steps, tol


def _switching_sets(fig: Figure8, c: LawCoordinates) -> SwitchingSets:
    psi, z1_eff = sp.symbols("psi_ z1eff_", real=True)
    steps, tol = _phi_tolerance(fig, c)  # eps_phi, or the rounding of phi(x) where that is larger
    # a forced point of D2 is the only one: travel passes the other without stopping
    at_d2 = ((sp.Eq(d2_point, 0) & (sp.Abs(sp.Abs(psi) - sp.pi / 2) <= tol))
             | (sp.Ne(d2_point, 0) & (sp.Abs(psi - d2_point * sp.pi / 2) <= tol)))
    # r = 0 iff x1 = x3 = 0; x3 has weight 2 under the dilation of (1), so its tolerance is
    # the geometric mean of eps_r (weight 1) and eps_z (weight 3)
    r_small = (sp.Abs(c.xb[0]) <= eps_r) & (sp.Abs(c.xb[2]) <= sp.sqrt(eps_r * eps_z))
    return SwitchingSets(steps, psi, z1_eff, far=sp.Abs(psi) >= sp.pi - tol, at_d2=at_d2,
                         at_gamma=sp.Abs(psi) <= tol, z1_ok=sp.Abs(z1_eff) <= eps_z,
                         z2_ok=sp.Abs(c.z2) <= eps_z, r_small=r_small, x2_ok=sp.Abs(c.xb[1]) <= eps_r)


def _plan(fig: Figure8, c: LawCoordinates, sets: SwitchingSets, rates: dict) -> PlanChoice:
    s_near, s_con, rn, rc, rg, rgc, cost_n, cost_c, cost_g, choice, cost_d, cost_gd, grow2 = sp.symbols(
        "snear_ scon_ rn_ rc_ rg_ rgc_ costn_ costc_ costg_ choice_ costd_ costgd_ grow2_", real=True)
    psi, r_x, z1_x, z2_x = sets.psi, c.r, c.z1, c.z2
    k4, g2u = rates["x4_far_per_r3"], rates["z2_d2"]
    c_far = {1: rates["c_far_plus"], -1: rates["c_far_minus"]}

    def t_z2(side, r_from, r_to):
        """Time of the z2 phase at D2 after moving r_from -> r_to at the far end of side (+-1)."""
        z2_then = z2_x + _pw((c_far[1], sp.Eq(side, 1)), (c_far[-1], True)) * (r_to**3 - r_from**3)
        return _pw((sp.Abs(z2_then) / (g2u * r_to**2), r_to > 0), (sp.oo, True))

    d2_dist = _pw((sp.Abs(psi - d2_point * sp.pi / 2), sp.Ne(d2_point, 0)),
                  (sp.Abs(psi) - sp.pi / 2, sp.Abs(psi) > sp.pi / 2), (sp.pi / 2 - sp.Abs(psi), True))
    steps = [
        (psi, c.phi - fig.gamma_c),
        # a forced direction makes both candidate ends the same end: the cost then only
        # decides whether to enlarge the loop first
        (s_near, _pw((direction, sp.Ne(direction, 0)), (_sgnp(psi), True))),
        (s_con, _pw((direction, sp.Ne(direction, 0)), (_sgnp(z1_x), True))),
        (rn, sp.cbrt(sp.Abs(z1_x + s_near * k4 * r_x**3) / k4)),
        (rc, sp.cbrt(r_x**3 + sp.Abs(z1_x) / k4)),
        (rg, sp.cbrt(sp.Abs(z2_x) / g2u)),
        (rgc, sp.cbrt(rg**3 + sp.Abs(z1_x) / k4)),
        (cost_n, sp.Abs(s_near * sp.pi - psi) + sp.Abs(r_x - rn) + t_z2(s_near, r_x, rn) + rn),
        (cost_c, sp.Abs(s_con * sp.pi - psi) + sp.Abs(r_x - rc) + t_z2(s_con, r_x, rc) + rc),
        (cost_g, _pw((sp.Abs(psi) + rg - r_x + sp.pi + rgc - rg + t_z2(s_con, rg, rgc) + rgc,
                      rg > r_x * (1 + sp.Rational(1, 10**9))), (sp.oo, True))),
        (choice, _pw((2, cost_g < sp.Min(cost_n, cost_c)), (0, cost_n <= cost_c), (1, True))),
        (cost_d, d2_dist + t_z2(1, r_x, r_x) + r_x),
        (cost_gd, _pw((sp.Abs(psi) + rg - r_x + sp.pi / 2 + t_z2(1, rg, rg) + rg,
                       rg > r_x * (1 + sp.Rational(1, 10**9))), (sp.oo, True))),
        (grow2, _pw((1, cost_gd < cost_d), (0, True))),
    ]
    costs = (cost_n, cost_c, cost_g, choice, rn, rc, rg, cost_d, cost_gd, grow2)
    return PlanChoice(steps, s_near, s_con, rg, choice, grow2, costs)


def _mode(sets: SwitchingSets, plan: PlanChoice) -> sp.Piecewise:
    """Which phase of Section III-D the state is in (MODE_TABLE), first match wins."""
    s, choice, grow2 = sets, plan.choice, plan.grow2
    return _pw(
        (_pw((Mode.ORIGIN, s.x2_ok), (Mode.D_TO_ZERO, True)), s.r_small & s.z1_ok & s.z2_ok),
        (Mode.EXIT_D, s.r_small),
        (Mode.R_TO_ZERO, s.z1_ok & s.z2_ok & s.at_gamma),
        (Mode.ENLARGE_R, s.at_gamma & ((~s.z1_ok & sp.Eq(choice, 2)) | (s.z1_ok & ~s.z2_ok & sp.Eq(grow2, 1)))),
        (Mode.Z1_AT_FAR_END, s.far & ~s.z1_ok & sp.Ne(choice, 2)),
        (Mode.Z2_AT_D2, s.at_d2 & s.z1_ok & ~s.z2_ok),
        (Mode.TRAVEL, True),
    )


def _decision(fig: Figure8, c: LawCoordinates, sets: SwitchingSets, plan: PlanChoice, g: list) -> Decision:
    branch, phi_far, z1_far, g1_far, g2_here, mode, m1, m2 = sp.symbols(
        "branch_ phifar_ z1far_ g1far_ g2_ mode_ mu1_ mu2_", real=True)
    psi, far, ph = sets.psi, sets.far, c.phi
    at = {r: c.r, d: c.d}
    travel_mu2 = _pw(
        (-branch, far),
        (_pw((-_sgnp(psi), sp.Eq(plan.choice, 2)), (plan.s_near, sp.Eq(plan.choice, 0)), (plan.s_con, True)),
         ~sets.z1_ok),
        (_pw((-_sgnp(psi), sp.Eq(plan.grow2, 1)),
             # within (-pi, pi]: a forced point of D2 is reached without crossing the far end
             (_sgnp(d2_point * sp.pi / 2 - psi), sp.Ne(d2_point, 0)),
             (-_sgnp(psi), sp.Abs(psi) > sp.pi / 2), (_sgnp(psi), True)),
         ~sets.z2_ok),
        (-_sgnp(psi), True),
    )
    steps = [
        (branch, _sgnp(c.xb[3])),
        (phi_far, fig.gamma_c + branch * sp.pi),
        (z1_far, c.xb[3] - fig.F[1].subs({**at, phi: phi_far})),
        (sets.z1_eff, _pw((z1_far, far), (c.z1, True))),
        (g1_far, g[3].subs({**at, phi: phi_far})),
        (g2_here, g[4].subs({**at, phi: ph})),
        (mode, _mode(sets, plan)),
        (m1, _pw(
            (-_sgnp(sp.cos(ph)), sp.Eq(mode, Mode.R_TO_ZERO)),
            (-_sgnp(z1_far * g1_far), sp.Eq(mode, Mode.Z1_AT_FAR_END)),
            (-_sgnp(c.z2 * g2_here), sp.Eq(mode, Mode.Z2_AT_D2)),
            (_sgnp(sp.cos(ph)), sp.Eq(mode, Mode.ENLARGE_R)),  # r_dot = C mu1 > 0
            (0, True),
        )),
        (m2, _pw((travel_mu2, sp.Eq(mode, Mode.TRAVEL)), (0, True))),
    ]
    return Decision(steps, branch, mode, m1, m2)


def _inputs_and_outputs(fig: Figure8, dyn: MuDynamics, c: LawCoordinates, sets: SwitchingSets,
                        plan: PlanChoice, dec: Decision, rates: dict) -> tuple[Steps, list[sp.Expr]]:
    """Stage 5: u_bar (Cases 1 and 4 in the original inputs, the others by (27)), then LAW_OUTPUTS."""
    ub1, ub2 = sp.symbols("ub1_ ub2_", real=True)
    mode, gc = dec.mode, fig.gamma_c
    ub = dyn.u_of_mu.subs({r: c.r, d: c.d, phi: c.phi, mu1: dec.mu1, mu2: dec.mu2})
    steps = [
        (ub1, _pw((0, sp.Eq(mode, Mode.D_TO_ZERO)), (sp.cos(gc), sp.Eq(mode, Mode.EXIT_D)),
                  (0, sp.Eq(mode, Mode.ORIGIN)), (ub[0], True))),
        (ub2, _pw((-_sgnp(c.xb[1]), sp.Eq(mode, Mode.D_TO_ZERO)), (0, sp.Eq(mode, Mode.EXIT_D)),
                  (0, sp.Eq(mode, Mode.ORIGIN)), (ub[1], True))),
    ]
    k4, g2u = rates["x4_far_per_r3"], rates["z2_d2"]
    cos_t, sin_t = sp.cos(theta), sp.sin(theta)
    outputs = [
        _pw(*[(k, sp.Eq(mode, i)) for i, k in enumerate(MODE_CASE)]),
        mode, dec.mu1, dec.mu2,
        cos_t * ub1 - sin_t * ub2,  # (39): u = Rot_theta u_bar
        sin_t * ub1 + cos_t * ub2,
        _pw((dec.branch * sp.pi, sets.far), (sets.psi, True)),
        c.r, c.d, sets.z1_eff, c.z2, dec.branch,
        # Case 4 leaves D radially along gamma to the loop on which both z can be steered
        # in a time of the order of its size: r^3 = |x4|/k4 + |x5|/g2u
        _pw((sp.cbrt(sp.Abs(c.xb[3]) / k4 + sp.Abs(c.xb[4]) / g2u), sp.Eq(mode, Mode.EXIT_D)), (plan.rg, True)),
    ]
    return steps, outputs


def switched_law(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> SwitchedLaw:
    """The static law at state X, for fig's gamma: coordinates, sets, plan, decision, then the inputs."""
    rates = switching_rates(fig, dyn)
    coords = _coordinates(fig, inv)
    sets = _switching_sets(fig, coords)
    plan = _plan(fig, coords, sets, rates)
    dec = _decision(fig, coords, sets, plan, _mu1_sensitivity(dyn))
    u_steps, outputs = _inputs_and_outputs(fig, dyn, coords, sets, plan, dec, rates)
    # the tolerance steps after the plan's (which do not read it): the plan cost is coordinates + plan alone
    steps = [*coords.steps, *plan.steps, *sets.steps, *dec.steps, *u_steps]
    return SwitchedLaw(coords, sets, plan, dec, steps, outputs)


def law_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """Assignments and outputs (LAW_OUTPUTS) of the static law at state X, for fig's gamma."""
    law = switched_law(fig, inv, dyn)
    return law.steps, law.outputs
