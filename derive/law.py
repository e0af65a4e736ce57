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

Modes (``mode`` output) and the paper's cases (``case``):
0 origin (Case 0); 1 d -> 0 (Case 1); 2 r -> 0 (Case 2); 3 z1 at the far end
of D1, 4 z2 at D2, 5 travel along the loop (Case 3); 6 exit from D (Case 4).
"""

from __future__ import annotations

import sympy as sp

from derive.dynamics import MuDynamics
from derive.model import X, d, mu1, mu2, phi, r
from derive.transform import Figure8, Inverse, Steps, _sgnp, r_steps, rotation_block, xi_steps

eps_phi, eps_r, eps_z = sp.symbols("eps_phi eps_r eps_z", positive=True)
theta = sp.Symbol("theta", real=True)

LAW_OUTPUTS = ("case", "mode", "mu1", "mu2", "u1", "u2", "psi", "r", "d", "z1", "z2", "branch")
MODE_CASE = (0, 1, 2, 3, 3, 3, 4)


def _pw(*pairs) -> sp.Piecewise:
    return sp.Piecewise(*pairs, evaluate=False)


def law_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """Assignments and outputs (LAW_OUTPUTS) of the static law at state X, for fig's gamma."""
    xb = sp.symbols("xb1:6", real=True)
    steps: Steps = list(zip(xb, rotation_block(theta) * sp.Matrix(X), strict=True))  # (36)-(38)
    st, r_x = r_steps(sp.Matrix(xb), inv)
    steps += st
    st, (r_x, d_x, ph, z1_x, z2_x) = xi_steps(fig, inv, sp.Matrix(xb), r_x)
    steps += st
    gc = fig.gamma_c
    psi, branch, phi_far, z1_far, z1_eff, g1_far, g2_here, mode, m1, m2, ub1, ub2 = sp.symbols(
        "psi_ branch_ phifar_ z1far_ z1eff_ g1far_ g2_ mode_ mu1_ mu2_ ub1_ ub2_", real=True)
    far = sp.Abs(psi) >= sp.pi - eps_phi
    at_d2 = sp.Abs(sp.Abs(psi) - sp.pi / 2) <= eps_phi
    at_gamma = sp.Abs(psi) <= eps_phi
    z1_ok = sp.Abs(z1_eff) <= eps_z
    z2_ok = sp.Abs(z2_x) <= eps_z
    # r = 0 iff x1 = x3 = 0; x3 has weight 2 under the dilation of (1), so its tolerance is
    # the geometric mean of eps_r (weight 1) and eps_z (weight 3)
    r_small = (sp.Abs(xb[0]) <= eps_r) & (sp.Abs(xb[2]) <= sp.sqrt(eps_r * eps_z))
    x2_ok = sp.Abs(xb[1]) <= eps_r
    # sensitivity of xi to mu1 from the derived dynamics ((26), corrected)
    g = [sp.diff(e, mu1) for e in dyn.xi_dot]
    steps += [
        (psi, ph - gc),
        (branch, _sgnp(xb[3])),
        (phi_far, gc + branch * sp.pi),
        (z1_far, xb[3] - fig.F[1].subs({r: r_x, d: d_x, phi: phi_far})),
        (z1_eff, _pw((z1_far, far), (z1_x, True))),
        (g1_far, g[3].subs({r: r_x, d: d_x, phi: phi_far})),
        (g2_here, g[4].subs({r: r_x, d: d_x, phi: ph})),
        (mode, _pw(
            (_pw((0, x2_ok), (1, True)), r_small & z1_ok & z2_ok),
            (6, r_small),
            (2, z1_ok & z2_ok & at_gamma),
            (3, far & ~z1_ok),
            (4, at_d2 & z1_ok & ~z2_ok),
            (5, True),
        )),
        (m1, _pw(
            (-_sgnp(sp.cos(ph)), sp.Eq(mode, 2)),
            (-_sgnp(z1_far * g1_far), sp.Eq(mode, 3)),
            (-_sgnp(z2_x * g2_here), sp.Eq(mode, 4)),
            (0, True),
        )),
        (m2, _pw(
            (_pw(
                (-branch, far),
                (_sgnp(psi), ~z1_ok),
                (_pw((-_sgnp(psi), sp.Abs(psi) > sp.pi / 2), (_sgnp(psi), True)), ~z2_ok),
                (-_sgnp(psi), True),
            ), sp.Eq(mode, 5)),
            (0, True),
        )),
    ]
    ub = dyn.u_of_mu.subs({r: r_x, d: d_x, phi: ph, mu1: m1, mu2: m2})
    steps += [
        (ub1, _pw((0, sp.Eq(mode, 1)), (sp.cos(gc), sp.Eq(mode, 6)), (0, sp.Eq(mode, 0)),
                  (ub[0], True))),
        (ub2, _pw((-_sgnp(xb[1]), sp.Eq(mode, 1)), (0, sp.Eq(mode, 6)), (0, sp.Eq(mode, 0)),
                  (ub[1], True))),
    ]
    c, s = sp.cos(theta), sp.sin(theta)
    outputs = [
        _pw(*[(k, sp.Eq(mode, i)) for i, k in enumerate(MODE_CASE) if i < 6], (4, True)),
        mode, m1, m2,
        c * ub1 - s * ub2,  # (39): u = Rot_theta u_bar
        s * ub1 + c * ub2,
        _pw((branch * sp.pi, far), (psi, True)),
        r_x, d_x, z1_eff, z2_x, branch,
    ]
    return steps, outputs
