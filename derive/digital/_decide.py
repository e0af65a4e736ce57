"""Stage 4 of the digital step: where a phase is over, the static law decides the next one."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.digital._base import (
    ARR_REL,
    ARR_SIG,
    CONTRACT,
    CYCLES_MAX,
    EPS_ARRIVE,
    EPS_SNAP,
    HALF,
    K_BALL,
    KR,
    KZ,
    MEM,
    MODE,
    N_FINISH,
    N_SIG,
    N_STALL,
    PHASES_MAX,
    PHI_TOL_MAX,
    STATUS,
    TOL_FLOOR,
    Z_DRIFT,
    _by_mode,
    _force_small_test,
    _is,
    _pw,
    _sgn,
    _syms,
    dt,
    tol,
    unit_input,
    x_floor,
)
from derive.digital._clock import Clock
from derive.digital._progress import Coords, Progress, _ball, far_end_radius
from derive.law import eps_phi, eps_r, eps_z
from derive.model import X, alpha, d, h1, h2, phi, r, z1, z2
from derive.transform import Figure8, Steps

# --- stage 4: where a phase is over, the law decides the next one -----------------------------

@dataclass(frozen=True)
class Decision:
    mode: sp.Symbol  # the next phase
    sign: sp.Symbol
    target: sp.Symbol
    tau0: sp.Symbol  # its remaining time when it starts
    arrive: sp.Symbol  # its arrival tolerance (in its remaining time)
    psi0: sp.Symbol  # psi where it starts (the law's)
    size: sp.Symbol  # homogeneous size of the state
    stall: sp.Symbol  # consecutive cycles that did not contract
    status: sp.Symbol  # STATUS_TABLE value
    steer1: sp.Symbol  # z1 / z2 steered in this cycle (hysteresis, see _law_with_hysteresis)
    steer2: sp.Symbol
    z1_ok: sp.Basic
    z2_ok: sp.Basic
    pending: sp.Symbol  # the status the run ends with once its loop is closed (0: none)
    noise_tau: sp.Symbol  # one standard deviation of the measured noise in the phase's remaining time


@dataclass(frozen=True)
class Tolerances:
    size: sp.Symbol  # homogeneous size of the state
    phi: sp.Symbol  # the law's eps_phi, eps_r, eps_z
    r: sp.Symbol
    z: sp.Symbol
    floor: sp.Symbol  # no x_i finer than this: tol / 8, or the measured noise


def _tolerances(c: Coords, p: Progress, clk: Clock) -> tuple[Steps, Tolerances]:
    """The law's tolerances, scaled to the cycle's loop (dilation of (1): weights 1, 1, 2, 3, 3),
    never finer than N_SIG x the measured noise (psi on a loop of radius r: the noise over r)."""
    size, loop, e_phi, e_r, e_z, floor = _syms("size_ loop_ ephi_ er_ ez_ floor_")
    xb = c.xb
    h_ang = p.kk * dt
    noise = N_SIG * clk.sigma
    steps: Steps = [
        (size, sp.Max(sp.Abs(xb[0]), sp.Abs(xb[1]), sp.sqrt(sp.Abs(xb[2])), sp.cbrt(sp.Abs(xb[3])),
                      sp.cbrt(sp.Abs(xb[4])))),
        (floor, x_floor(clk.sigma)),
        # the size the tolerances follow: the loop (and z2), not the offset d, which no travel
        # drifts, nor z1, which jumps by 3 pi alpha r^3 across the branch cut at the far end
        (loop, sp.Max(p.rmax, sp.cbrt(sp.Abs(c.z2)))),
        (e_phi, sp.Min(PHI_TOL_MAX, sp.Max(EPS_SNAP, noise / sp.Max(c.r, floor)))),
        (e_r, sp.Max(KR * loop, floor)),
        (e_z, sp.Max((Z_DRIFT * h_ang**2 * (alpha + alpha**2) + KZ) * loop**3, floor)),
    ]
    return steps, Tolerances(size, e_phi, e_r, e_z, floor)


def _law_with_hysteresis(law_steps: Steps, c: Coords, p: Progress, clk: Clock, tols) -> tuple[Steps, tuple]:
    """The law's steps with its hysteresis on decisions (not on the state: the state is measured).

    - a z found not steered at one decision of a cycle stays "not steered" until its phase has
      run (3 or 7 for z1; 4 or 7 for z2), so that the drift of the sampled travels cannot move a
      z that sits at the tolerance back and forth across it;
    - within a cycle each z is steered at most once (robustness to measurement noise): once its
      phase has run it counts as steered for the rest of the cycle, and the next cycle, at the
      residual's size, corrects what noise and hold errors left (memory: plan_end / plan_d2 = -1;
      z1's phase at the far end moves z2, so it clears z2's mark);
    - the law's two cost choices (which end of D1 or enlarge first; enlarge for z2 or not) are
      kept from the decision that made them until their action phase starts.
    """
    m = MEM
    e_z = tols.z
    sym = c.sym
    need1, need2, steer1, steer2 = _syms("need1_ need2_ steer1_ steer2_")
    same = sp.Eq(p.cycle, m["cycle"])
    mode_m, plan1, plan2 = m["mode"], m["plan_end"], m["plan_d2"]
    same_started = same & sp.Eq(clk.started, 1)
    steps: Steps = [
        (need1, _pw((1, _is(plan1) & same), (0, True))),
        (need2, _pw((1, _is(plan2) & same), (0, True))),
        (steer1, _pw((1, same_started & ((plan1 < -HALF) | sp.Eq(mode_m, MODE["Z1_AT_FAR_END"]))), (0, True))),
        (steer2, _pw((1, same_started & (((plan2 < -HALF) & sp.Ne(mode_m, MODE["Z1_AT_FAR_END"]))
                                         | sp.Eq(mode_m, MODE["Z2_AT_D2"]))), (0, True))),
    ]
    z1e, z2 = sym["z1eff_"], c.z2
    out = []
    lock = {"choice_": (plan1, sym["costg_"], 3), "grow2_": (plan2, sym["costgd_"], 2)}
    for s, e in law_steps:
        e = _force_small_test(_force_small_test(e, z1e, need1, False), z2, need2, False)
        e = _force_small_test(_force_small_test(e, z1e, steer1, True), z2, steer2, True)
        e = e.subs({eps_phi: tols.phi, eps_r: tols.r, eps_z: e_z})
        if str(s) in lock:
            mem, cost, kept = lock[str(s)]
            e = _pw((mem - 1, _is(mem) & same & ((mem < kept - HALF) | (cost < sp.Float(1e300)))), (e, True))
        out.append((s, e))
    z1_ok = ((sp.Abs(z1e) <= e_z) | _is(steer1)) & (need1 < HALF)
    z2_ok = ((sp.Abs(z2) <= e_z) | _is(steer2)) & (need2 < HALF)
    return steps + out, (steer1, steer2, z1_ok, z2_ok)


def _next_set(p, s, e_phi):
    """The next multiple of pi/2 strictly beyond p + s 2 e_phi in the direction s."""
    q = (p + s * 2 * e_phi) / (sp.pi / 2)
    return _pw(((sp.floor(q) + 1) * sp.pi / 2, s > 0), ((sp.ceiling(q) - 1) * sp.pi / 2, True))


def close_sensitivity(fig: Figure8) -> sp.Expr:
    """max_i |dE_i / dphi| at phi = gamma, E = (x3, x4, x5) where Case 2 then Case 1 end from x(r, d, phi, 0, 0).

    Case 2 runs h1 of (1) until x1 = 0, Case 1 h2 until x2 = 0 (both straight in x1, x2): from phi = gamma
    they end on the origin for every r and d (E = (0, z1, z2) there, which is checked), from a travel that
    lands delta off gamma at E ~ dE/dphi delta, which no later phase of the cycle removes.
    """
    s = sp.Symbol("s_", real=True)
    x1, x2, x3, x4, x5 = X
    x3s = x3 + h1[2] * (s - x1)  # along h1 x2 is constant, x3' = -x2
    x3e = x3s.subs(s, 0)
    x4e = x4 + sp.integrate(h1[3].subs({x1: s, x3: x3s}, simultaneous=True), (s, x1, 0))
    x5e = x5 + sp.integrate(h1[4], (s, x1, 0)) + sp.integrate(h2[4].subs({x1: 0, x2: s, x3: x3e}), (s, x2, 0))
    on = dict(zip(X, fig.x, strict=True))
    end = [sp.expand(e.subs(on, simultaneous=True)) for e in (x3e, x4e, x5e)]
    at = {phi: fig.gamma_c}
    if [sp.simplify(e.subs(at)) for e in end] != [0, z1, z2]:
        raise ValueError("Case 2 then Case 1 from phi = gamma do not end on (0, z1, z2)")
    return sp.Max(*[sp.Abs(sp.factor(sp.simplify(sp.diff(e, phi).subs(at)))) for e in end])


def _travel_arrival(c: Coords, fig: Figure8, tols, kk, target) -> tuple[Steps, sp.Expr]:
    """A travel's arrival tolerance (in its remaining time): psi within EPS_ARRIVE or eps_phi / 8; the
    unit-input law's travel onto gamma (the law travels there once z1 = 0) within floor / max|dE/dphi|:
    Case 2 and Case 1 follow, and end within the floor only from there (close_sensitivity); no loop of
    the cycle is left to remove the rest."""
    sens, closing, arr_psi = _syms("nsens_ nclose_ narrpsi_")
    steps: Steps = [
        (sens, close_sensitivity(fig).subs({r: c.r, d: c.d}, simultaneous=True)),
        (closing, _pw((1, _is(unit_input) & (sens > 0)), (0, True))),
        (arr_psi, sp.Max(EPS_ARRIVE, tols.phi / 8) / kk),
    ]
    on_gamma = _is(closing) & (sp.cos(target) > HALF)
    return steps, _pw((sp.Min(arr_psi, tols.floor / (sens * kk)), on_gamma), (arr_psi, True))


def _decide(c: Coords, p: Progress, clk: Clock, lo: dict, tols, hyst, fig: Figure8, k4,
            g2_d2) -> tuple[Steps, Decision]:
    m = MEM
    xb, r_x = c.xb, c.r
    size, e_z, floor = tols.size, tols.z, tols.floor
    steer1, steer2, z1_ok, z2_ok = hyst
    C = sp.cos(c.phi)
    cg = sp.cos(fig.gamma_c)
    law_mode, law_mu1, law_mu2 = c.sym["mode_"], c.sym["mu1_"], c.sym["mu2_"]
    new_mode, new_sign, psi0, new_target, tau0, arrive, stall, status, noise_tau = _syms(
        "nmode_ nsign_ psi0_ ntarget_ tau0_ narrive_ nstall_ nstatus_ nnoise_")
    started = sp.Eq(clk.started, 1)
    x_arrive = x_floor(clk.sigma, sp.Min(TOL_FLOOR * tol, sp.Abs(tau0) / 4))
    rz = far_end_radius(fig, c, new_target, k4)
    g2 = g2_d2.subs(r, r_x)
    arr_steps, arr_travel = _travel_arrival(c, fig, tols, p.kk, new_target)
    pending, finish = _syms("npend_ nfin_")
    steps: Steps = [
        # a cycle that did not contract (its start above CONTRACT x the previous start) is counted;
        # (a cycle of Case 2 / Case 1 alone, that only removes x1 / x2, is not judged)
        (stall, _pw((m["stall"] + 1, started & _is(p.cycle_end) & _is(m["looped"])
                     & (size > CONTRACT * m["size_cycle"])),
                    (0, started & _is(p.cycle_end) & _is(m["looped"])), (m["stall"], True))),
        # the run ends without tol (the status it will end with is pending) after N_STALL such cycles
        # or at the limits of cycles / phases; it first closes the loop: Case 2 then Case 1 remove x1_bar
        # and x2_bar (up to N_FINISH phases), so that it never stops on an open loop
        (pending, _pw((m["pending"], _is(m["pending"])), (STATUS["STALLED"], stall >= N_STALL),
                      (STATUS["EXHAUSTED"], (p.cycle > CYCLES_MAX) | (m["n_phases"] >= PHASES_MAX)), (0, True))),
        (finish, _pw((MODE["R_TO_ZERO"], (sp.Abs(xb[0]) > floor) & (m["n_finish"] < N_FINISH)),
                     (MODE["D_TO_ZERO"], (sp.Abs(xb[1]) > floor) & (m["n_finish"] < N_FINISH)), (0, True))),
        # at the start of a cycle (its tolerances the residual's, no hysteresis), the law calls the state
        # its origin, x1_bar and x2_bar are within the floor, and the floor is the measurement noise or
        # the input quantum, not tol: ultimately bounded there
        (status, _pw((STATUS["DIVERGING"], started & _ball(xb, m["size0"], K_BALL)),
                     (pending, _is(pending) & sp.Eq(finish, 0)),
                     (STATUS["BOUNDED"], sp.Eq(law_mode, 0) & (sp.Abs(xb[0]) <= floor) & (sp.Abs(xb[1]) <= floor)
                      & (floor > TOL_FLOOR * tol) & sp.Ne(p.cycle, m["cycle"])), (0, True))),
        # the law's tolerances follow the cycle's loop, so it can call a state "origin" that is
        # not within tol yet: then remove x1_bar (Case 2 on the radial segment), then x2_bar
        # (Case 1), and the next cycle's tolerances follow the residual. Every Case 2 is followed
        # by Case 1: the offset d is removed at the end of every cycle, never carried into the next
        (new_mode, _pw((finish, _is(pending)),
                       (MODE["D_TO_ZERO"], sp.Eq(m["mode"], MODE["R_TO_ZERO"]) & started & (sp.Abs(xb[1]) > floor)),
                       (MODE["R_TO_ZERO"], sp.Eq(law_mode, 0) & (sp.Abs(xb[0]) > floor)),
                       (MODE["D_TO_ZERO"], sp.Eq(law_mode, 0) & (sp.Abs(xb[1]) > floor)),
                       (MODE["EXIT_D"], sp.Eq(law_mode, 0)), (law_mode, True))),
        (psi0, lo["psi"]),
        *arr_steps,
        (new_sign, _by_mode(new_mode, {"D_TO_ZERO": _sgn(xb[1]), "R_TO_ZERO": _sgn(xb[0]), "Z1_AT_FAR_END": law_mu1,
                                       "Z2_AT_D2": law_mu1, "TRAVEL": law_mu2, "ENLARGE_R": law_mu1}, 1)),
        (new_target, _by_mode(new_mode, {"Z1_AT_FAR_END": c.sym["branch_"],
                                         "TRAVEL": _next_set(psi0, new_sign, tols.phi),
                                         "EXIT_D": lo["r_target"], "ENLARGE_R": lo["r_target"]}, 0)),
        (tau0, _by_mode(new_mode, {
            "D_TO_ZERO": sp.Abs(xb[1]), "R_TO_ZERO": sp.Abs(xb[0]),
            "Z1_AT_FAR_END": (rz - r_x) / (C * new_sign),
            "Z2_AT_D2": -c.z2 / (g2 * new_sign),
            "TRAVEL": new_sign * (new_target - psi0) / p.kk,
            "EXIT_D": new_target - cg * xb[0],
            "ENLARGE_R": (new_target - r_x) / sp.Abs(C)}, 0)),
        # how close to its set a phase must come, in its own remaining time: r* to the accuracy
        # that leaves z1 within eps_z / 2 (z1 = x4 - b k4 r^3), z2 within eps_z / 2, psi within
        # EPS_ARRIVE, x1 or x2 within tol / 8, the loop of exit D / enlarge within 1e-3; and never
        # finer than the measured noise makes the remaining time (N_SIG sigma through tau(x): r and r*
        # carry it once each, z2 over its rate, psi over r; noise_tau: one sigma of it): ARR_SIG sigma,
        # and the watchdog allows N_SIG sigma
        (noise_tau, clk.sigma * _by_mode(new_mode, {
            "Z1_AT_FAR_END": 2, "Z2_AT_D2": (1 + 3 * r_x**2) / sp.Max(sp.Abs(g2), floor),
            "TRAVEL": 1 / (sp.Max(r_x, floor) * p.kk)}, 1)),
        (arrive, sp.Max(_by_mode(new_mode, {
            # (tol / 8 no coarser than a quarter of the phase: planned over 2 samples, an x1 or x2 just
            # above it would otherwise arrive after the first, a phase of one sample; the noise and the
            # quantum parts of the floor stay, as no input resolves finer)
            "D_TO_ZERO": x_arrive, "R_TO_ZERO": x_arrive,
            "Z1_AT_FAR_END": e_z / (6 * k4 * sp.Max(rz, r_x) ** 2 + e_z / sp.Max(sp.Abs(tau0), floor)),
            "Z2_AT_D2": e_z / (2 * sp.Abs(g2) + e_z / sp.Max(sp.Abs(tau0), floor)),
            "TRAVEL": arr_travel},
            ARR_REL * sp.Abs(tau0) + floor),
            ARR_SIG * noise_tau)),
    ]
    return steps, Decision(new_mode, new_sign, new_target, tau0, arrive, psi0, size, stall, status, steer1,
                           steer2, z1_ok, z2_ok, pending, noise_tau)
