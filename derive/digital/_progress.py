"""Stages 2-3 of the digital step: the law's coordinates of the predicted state, the phase's measured
progress and whether it is over."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.digital._base import (
    DRIFT_MAX,
    H_RES,
    K_BALL,
    K_MAX,
    MEM,
    MODE,
    N_LAND,
    N_SIG,
    N_STOP,
    R_STAR_ROUND,
    WATCHDOG,
    _by_mode,
    _in_modes,
    _is,
    _pw,
    _syms,
    _wrap,
    dt,
    tol,
    x_floor,
)
from derive.digital._clock import Clock
from derive.model import d, phi, r
from derive.transform import Figure8, Steps

# --- stage 2 is the law's coordinates: derive/law.py, at the predicted state ----------------

@dataclass(frozen=True)
class Coords:
    xb: tuple[sp.Symbol, ...]  # the pre-rotated state (36)-(38)
    r: sp.Symbol
    d: sp.Symbol
    phi: sp.Symbol
    z2: sp.Symbol
    sym: dict  # every symbol the law assigns, by name


# --- stage 3: the phase's measured progress and whether it is over ----------------------------

@dataclass(frozen=True)
class Progress:
    tau: sp.Symbol  # remaining time of the current phase (unit inputs), measured
    psi_u: sp.Symbol  # psi continued from the previous sample across the branch cut
    psi_err: sp.Symbol  # mu1 phases: psi off their set (wrapped)
    over: sp.Symbol  # 1: the phase is over, the law decides at this sample
    out_cycle: sp.Symbol  # 1: the state left the cycle's ball (ends the cycle)
    cycle_end: sp.Symbol  # 1: this sample ends a cycle
    cycle: sp.Symbol  # the cycle this sample belongs to
    kk: sp.Symbol  # travel speed of a phase started now
    rmax: sp.Symbol  # the largest loop of the cycle so far
    done: sp.Symbol  # 1: max|x_i| <= tol measured (at the instant the new input starts)
    stop: sp.Symbol  # 1: the watchdog stopped the phase


def far_end_radius(fig: Figure8, c: Coords, b, k4) -> sp.Expr:
    """r* of the z1 phase on side b of the far end of D1: z1 = 0 there, r*^3 = r^3 + z1_b / (b k4).

    z1_b = x4_bar - F(r, d, phi_b) is z1 on side b (phi_b = phi continued to that side of the branch
    cut): it does not move with mu2, so neither does r* when psi is held onto the set (at the far
    end itself it is r*^3 = b x4_bar / k4, as x4_bar - F = x4_bar - b k4 r^3 there).
    """
    phi_far = fig.gamma_c + b * sp.pi
    phi_b = phi_far + _wrap(c.phi - phi_far)
    z1_b = c.xb[3] - fig.F[1].subs({r: c.r, d: c.d, phi: phi_b}, simultaneous=True)
    return sp.cbrt(sp.Max(c.r**3 + z1_b / (b * k4), 0))


def _far_end_steps(fig: Figure8, c: Coords, b, k4, when) -> tuple[Steps, sp.Symbol]:
    """far_end_radius as steps that each compute only while `when` holds (phi_b, its cos and sin
    first: a CSE would hoist them out of one guarded expression, and the scalar kernel compute them
    at every sample)."""
    pb, cb, sb, rs = _syms("phib_ cphib_ sphib_ rstar_")
    phi_far = fig.gamma_c + b * sp.pi
    expr = far_end_radius(fig, c, b, k4)
    expr = expr.subs(phi_far + _wrap(c.phi - phi_far), pb).subs({sp.cos(pb): cb, sp.sin(pb): sb})
    steps = [(pb, _pw((phi_far + _wrap(c.phi - phi_far), when), (0, True))),
             (cb, _pw((sp.cos(pb), when), (0, True))), (sb, _pw((sp.sin(pb), when), (0, True))),
             (rs, _pw((expr, when), (0, True)))]
    return steps, rs


def _ball(xb, size, k) -> sp.Basic:
    """The state is outside k x the homogeneous size `size` (weights 1, 1, 2, 3, 3)."""
    s = k * size
    return sp.Or(sp.Abs(xb[0]) > s, sp.Abs(xb[1]) > s, sp.Abs(xb[2]) > s**2, sp.Abs(xb[3]) > s**3,
                 sp.Abs(xb[4]) > s**3)


def _progress(clk: Clock, c: Coords, fig: Figure8, k4, g2_d2) -> tuple[Steps, Progress]:
    m = MEM
    xb, r_x, ph = c.xb, c.r, c.phi
    gc = fig.gamma_c
    cg = sp.cos(gc)
    C = sp.cos(ph)
    tau, psi_u, psi_err, over, out_c, cyc_end, cyc, kk, rmax, done, xinf, stop, round_tau = _syms(
        "tauc_ psiu_ psierr_ over_ outc_ cycend_ cyclen_ kk_ rmaxn_ done_b_ xinf_ stop_ rndtau_")
    mode_m, sign_m, target_m, k_m = m["mode"], m["sign"], m["target"], m["k"]
    # the far end's r* (target holds the branch b) and psi continued across the cut, each computed only
    # in the mode that needs it (a step of its own, so that no CSE hoists its trig out of the branch)
    far_steps, rstar = _far_end_steps(fig, c, target_m, k4, sp.Eq(mode_m, MODE["Z1_AT_FAR_END"]))
    started = sp.Eq(clk.started, 1)
    # the floor of x1, x2 (see _tolerances): Case 1 follows Case 2 only beyond it
    p_floor = x_floor(clk.sigma)
    steps: Steps = [
        *far_steps,
        (xinf, sp.Max(*[sp.Abs(v) for v in clk.xp])),
        (done, _pw((1, _is(m["status"]) | (xinf <= tol)), (0, True))),
        (psi_u, _pw((m["psi_prev"] + _wrap(ph - gc - m["psi_prev"]), sp.Eq(mode_m, MODE["TRAVEL"])),
                    (m["psi_prev"], True))),
        (tau, _by_mode(mode_m, {
            "D_TO_ZERO": sign_m * xb[1],
            "R_TO_ZERO": sign_m * xb[0],
            "Z1_AT_FAR_END": (rstar - r_x) / (C * sign_m),
            "Z2_AT_D2": -c.z2 / (g2_d2.subs(r, r_x) * sign_m),
            "TRAVEL": sign_m * (target_m - psi_u) / k_m,
            "EXIT_D": target_m - cg * xb[0],
            "ENLARGE_R": (target_m - r_x) / sp.Abs(C),
        }, 0)),
        # the rounding of r* in tau0 and tau (z1 phase only: the other remaining times carry no cube root)
        (round_tau, _pw((2 * R_STAR_ROUND * sp.Max(r_x, rstar) / sp.Abs(C), sp.Eq(mode_m, MODE["Z1_AT_FAR_END"])),
                        (0, True))),
        (psi_err, _pw((_wrap(ph - gc - m["psi_set"]), _in_modes(mode_m, "Z1_AT_FAR_END", "Z2_AT_D2", "ENLARGE_R")),
                      (0, True))),
        (out_c, _pw((1, started & _ball(xb, m["size_cycle"], K_BALL)), (0, True))),
        # a watchdog: after 3 samples the measured progress must be >= WATCHDOG x the commanded one
        (stop, _pw((1, (m["n_phase"] >= 3) & (sp.Abs(m["tau0"]) - sp.Abs(tau) < WATCHDOG * m["cmd"] - m["arrive"]
                                                 - N_SIG * m["noise_tau"] - round_tau)),
                   (1, _in_modes(mode_m, "Z1_AT_FAR_END", "Z2_AT_D2", "ENLARGE_R")
                    & (sp.Abs(psi_err) > sp.Max(DRIFT_MAX, 2 * N_SIG * clk.sigma / sp.Max(r_x, tol)))),
                   (0, True))),
        (over, _pw((1, ~started | (sp.Abs(tau) <= m["arrive"]) | (m["n_land"] >= N_LAND) | _is(stop)
                    | _is(out_c)), (0, True))),
        # a cycle ends with Case 1, or Case 2 when no Case 1 follows, or when it leaves its ball
        (cyc_end, _pw((1, started & _is(over) & (sp.Eq(mode_m, MODE["D_TO_ZERO"]) | _is(out_c)
                                                    | (_is(stop) & (m["n_stop"] >= N_STOP - 1))
                                                    | (sp.Eq(mode_m, MODE["R_TO_ZERO"])
                                                       & (sp.Abs(xb[1]) <= p_floor)))), (0, True))),
        (cyc, _pw((m["cycle"] + 1, ~started | _is(cyc_end)), (m["cycle"], True))),
        # the travels of later cycles are faster; a cycle that did not contract travels slower
        (kk, _pw((1, cyc <= 1), (sp.Min(K_MAX, H_RES / dt), True))),
        (rmax, _pw((r_x, sp.Ne(cyc, m["cycle"])), (sp.Max(m["r_max"], r_x), True))),
    ]
    _ = cg
    return steps, Progress(tau, psi_u, psi_err, over, out_c, cyc_end, cyc, kk, rmax, done, stop)
