"""Stage 5 of the digital step: the input of the active phase, through the actuator, and the next memory."""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.digital._base import (
    EPS_SNAP,
    H_UNIT,
    HALF,
    HOLD_MAX,
    K_BALL,
    K_HOLD,
    K_Z,
    MEM,
    MEMORY,
    MODE,
    MUZ_MAX,
    N_LAG,
    N_SIG,
    STATUS,
    _by_mode,
    _clip,
    _in_modes,
    _is,
    _pw,
    _sgn,
    _syms,
    _wrap,
    dt,
    hold_flow,
    lag,
    t_in,
    tol,
    u_max,
    u_min,
    unit_input,
)
from derive.digital._clock import Clock
from derive.digital._decide import Decision
from derive.digital._drift import closing_hold
from derive.digital._progress import Coords, Progress, _ball
from derive.dynamics import MuDynamics
from derive.model import X, alpha, d, mu1, mu2, phi, r
from derive.transform import Figure8, Steps


@dataclass(frozen=True)
class Active:
    """The phase that runs at this sample: the new one where the last is over, else the current one."""

    over: sp.Basic  # the condition "a phase is over at this sample"
    gain: tuple[sp.Symbol, sp.Symbol]  # the measured actuator (re-estimated where a phase ends)
    bias: tuple[sp.Symbol, sp.Symbol]
    mode: sp.Symbol
    sign: sp.Symbol
    target: sp.Symbol
    tau: sp.Symbol
    k: sp.Symbol
    arrive: sp.Symbol
    speed: sp.Symbol
    psi_set: sp.Symbol
    status: sp.Symbol  # STATUS_TABLE value after this sample
    term: sp.Symbol  # 1: the run has ended (u = 0)

    def pick(self, new, old):
        return _pw((new, self.over), (old, True))


def _active(p: Progress, dc: Decision, est: dict) -> tuple[Steps, Active]:
    m = MEM
    over = _is(p.over)
    ga, ba = _syms("ga1_ ga2_"), _syms("ba1_ ba2_")
    mode_a, sign_a, target_a, tau_a, k_a, arrive_a, speed_a, pset_a, status_o, term = _syms(
        "modea_ signa_ targeta_ taua_ ka_ arrivea_ speeda_ pseta_ statuso_ term_")
    a = Active(over, ga, ba, mode_a, sign_a, target_a, tau_a, k_a, arrive_a, speed_a, pset_a, status_o, term)
    speed_r = sp.Symbol("speedr_", real=True)
    steps: Steps = [
        *[(ga[i], a.pick(1 + est[f"dg{i + 1}"], 1 + m[f"dg{i + 1}"])) for i in range(2)],
        *[(ba[i], a.pick(est[f"b{i + 1}"], m[f"b{i + 1}"])) for i in range(2)],
        (mode_a, a.pick(dc.mode, m["mode"])),
        (sign_a, a.pick(dc.sign, m["sign"])),
        (target_a, a.pick(dc.target, m["target"])),
        (tau_a, a.pick(dc.tau0, p.tau)),
        (k_a, a.pick(p.kk, m["k"])),
        (arrive_a, a.pick(dc.arrive, m["arrive"])),
        # at least two samples per phase (no mode change in two successive samples) and N_LAG time
        # constants of a told lag; the unit-input law is not held to the paper's speed 1 (its sig0 below)
        (speed_r, a.pick(sp.Abs(dc.tau0) / sp.Max(2 * dt, N_LAG * lag), m["speed"])),
        (speed_a, _pw((speed_r, _is(unit_input)), (sp.Min(1, speed_r), True))),
        # mu1 phases hold psi on their set (a multiple of pi/2)
        (pset_a, a.pick(sp.pi / 2 * sp.floor(dc.psi0 / (sp.pi / 2) + HALF), m["psi_set"])),
        (status_o, _pw((m["status"], _is(m["status"])), (STATUS["REACHED"], _is(p.done)),
                       (dc.status, over), (0, True))),
        (term, _pw((1, status_o > HALF), (0, True))),
    ]
    return steps, a


MU1_MODES = ("Z1_AT_FAR_END", "Z2_AT_D2", "ENLARGE_R")


def _phase_input(c: Coords, clk: Clock, fig: Figure8, dyn: MuDynamics, a: Active,
                 plans: dict) -> tuple[Steps, dict]:
    """The active phase's input for the plant (u of (1) over the sample), scaled to land on its set."""
    r_x, ph, th = c.r, c.phi, clk.theta
    gc = fig.gamma_c
    cg = sp.cos(gc)
    ub1u, ub2u, umag, sig0, sraw, land, sig1, smin, sig, perr, mu2h, dpsi, phim, ub1, ub2, u1r, u2r, dband = _syms(
        "ub1u_ ub2u_ umag_ sig0_ sraw_ land_ sig1_ smin_ sig_ perr_ mu2h_ dpsi_ phim_ ubf1_ ubf2_ u1r_ u2r_ dband_")
    unorm, uinv, tcap, sunit, nsent, u1s, u2s = _syms("unorm_ uinv_ tcap_ sunit_ nsent_ u1s_ u2s_")
    u_mu = dyn.u_of_mu
    at = {r: r_x, d: c.d}
    u_const = u_mu.subs({**at, phi: ph, mu1: a.sign, mu2: 0})
    u_trav = u_mu.subs({**at, phi: ph, mu1: 0, mu2: a.sign * a.k})
    travel = sp.Eq(a.mode, MODE["TRAVEL"])
    steps: Steps = [
        (ub1u, _by_mode(a.mode, {"D_TO_ZERO": 0, "R_TO_ZERO": -a.sign, "TRAVEL": u_trav[0], "EXIT_D": cg}, u_const[0])),
        (ub2u, _by_mode(a.mode, {"D_TO_ZERO": -a.sign, "R_TO_ZERO": 0, "TRAVEL": u_trav[1], "EXIT_D": 0}, u_const[1])),
        # |u_i| of (1), i.e. after the rotation (39) and divided by the measured gains: what is sent
        (umag, sp.Max(sp.Abs(sp.cos(th) * ub1u - sp.sin(th) * ub2u) / a.gain[0],
                      sp.Abs(sp.sin(th) * ub1u + sp.cos(th) * ub2u) / a.gain[1])),
        # the unit-input law: ||u|| = 1 (the law's input at unit speed has norm unorm; (1) is driftless, so
        # its samples run on the unit clock), a travel at most H_UNIT rad a sample
        # (one subexpression a step: the steps after keep their CSE temporaries, and so their rounding)
        # (the paper's law pays one comparison a step for them)
        (unorm, _pw((sp.sqrt(ub1u**2 + ub2u**2), _is(unit_input)), (0, True))),
        (uinv, _pw((1 / unorm, unorm > 0), (0, True))),
        (tcap, _pw((sp.Min(uinv, H_UNIT / (sp.Abs(a.k) * dt)), travel & (unorm > 0)), (uinv, True))),
        (sunit, _pw((sp.Min(a.speed, tcap), _is(unit_input) & (unorm > 0)), (sp.Min(1, a.speed), True))),
        # |u_i| <= u_max (0: no limit) by slowing the phase down ((1) is driftless), per sample
        (sig0, _pw((sp.Min(sunit, u_max / umag), (u_max > 0) & (umag > 0)), (sunit, True))),
        # land on the set: the measured remaining time over dt (signed: past the set, reverse); the
        # measured actuator gains make a unit of sig one unit of remaining time
        (sraw, a.tau / dt),
        (land, _pw((1, sp.Abs(sraw) <= sig0 * (1 + sp.Rational(1, 10**9))), (0, True))),
        (sig1, _clip(sraw, -sig0, sig0)),
        # never below what the actuator expresses: |u_i| >= u_min (a quantum; 0: no minimum)
        (smin, _pw((sp.Min(sig0, u_min / umag), (u_min > 0) & (umag > 0)), (0, True))),
        (sig, _pw((_sgn(sig1) * smin, sp.Abs(sig1) < smin), (sig1, True))),
        (dpsi, _pw((a.sign * a.k * sig * dt, travel), (0, True))),
        # mu1 phases hold psi on their set with mu2 (which moves neither r, d nor z), beyond the noise
        (perr, _pw((_wrap(ph - gc - a.psi_set), _in_modes(a.mode, *MU1_MODES)), (0, True))),
        # the psi noise over r: the hold's gain falls with it, so that it averages the noise out instead
        # of sending it on (K_HOLD per sample without noise)
        (dband, sp.Max(EPS_SNAP / 2, N_SIG * clk.sigma / sp.Max(r_x, tol))),
        (mu2h, -_clip(K_HOLD * EPS_SNAP / (2 * dband) * (perr - _clip(perr, -EPS_SNAP / 2, EPS_SNAP / 2)) / dt,
                      -HOLD_MAX, HOLD_MAX)),
        (phim, ph + _pw((dpsi, travel), (mu2h * dt, True)) / 2),  # (27) at the mid-sample phi
    ]
    u_trav_mid = u_mu.subs({**at, phi: phim, mu1: 0, mu2: a.sign * a.k * sig})
    u_mu1_mid = u_mu.subs({**at, phi: phim, mu1: a.sign * sig, mu2: mu2h})
    steps += [
        (ub1, _by_mode(a.mode, {"TRAVEL": u_trav_mid[0], **{n: u_mu1_mid[0] for n in MU1_MODES}}, sig * ub1u)),
        (ub2, _by_mode(a.mode, {"TRAVEL": u_trav_mid[1], **{n: u_mu1_mid[1] for n in MU1_MODES}}, sig * ub2u)),
    ]
    hold_steps, uz = _z_hold(c, clk, fig, dyn, a, sig, sig0, phim, plans)
    ubz = _syms("ubz1_ ubz2_")
    # (after the steps above: their CSE temporaries keep their names, and so their terms' order and the
    # paper's law its rounding)
    steps += [
        *hold_steps,
        (ubz[0], ub1 + uz[0]), (ubz[1], ub2 + uz[1]),
        (u1r, sp.cos(th) * ubz[0] - sp.sin(th) * ubz[1]),  # (39): what the plant should receive over the sample
        (u2r, sp.sin(th) * ubz[0] + sp.cos(th) * ubz[1]),
        # the unit-input law never above ||u|| = 1: the mid-sample travel and the hold of psi add to the norm
        # set at the sample's start (by a few %: the phase lands a sample later, as measured)
        (nsent, _pw((sp.sqrt(u1r**2 + u2r**2), _is(unit_input)), (0, True))),
        (u1s, _pw((u1r / nsent, _is(unit_input) & (nsent > 1)), (u1r, True))),
        (u2s, _pw((u2r / nsent, _is(unit_input) & (nsent > 1)), (u2r, True))),
    ]
    return steps, {"sig": sig, "land": land, "dpsi": dpsi, "u": (u1s, u2s)}


ANGLE_MIN = sp.Rational(1, 10**12)


def _z_hold(c: Coords, clk: Clock, fig: Figure8, dyn: MuDynamics, a: Active, sig, sig0, phim,
            plans: dict) -> tuple[Steps, tuple]:
    """The unit-input law's travels after the cycle's z1 phase hold a z on 0 with mu1 (as mu1 phases hold
    psi with mu2): the part (uz1, uz2) of u it adds, exactly 0 for the paper's law.

    A held travel drifts z by O(h^2 r^3) a quarter loop; what drifts after the phase that steered it stays
    for the next cycle. By the plans of this sample: z1 until the z2 phase has run (plan_end = -1 once
    the z1 phase has, plan_d2 = -1 once the z2 phase has; the z2 phase steers what the hold moves in z2),
    both after it (the last travel, onto gamma: Case 2 and Case 1 then end on (0, z1, z2)). z1 is read
    on the branch nearest 0 (it jumps by 3 pi alpha r^3 across the cut at the far end).
    """
    r_x = c.r
    zfix, zsel, g1z, jump, z1w, z1c, zerr, muz = _syms("zfix_ zsel_ g1z_ zjump_ z1w_ z1c_ zerr_ muz_")
    close, mu_c = _syms("zclose_ muc_")
    uz = _syms("uz1_ uz2_")
    z1m = c.sym["z1_"]
    at = {r: r_x, d: c.d}
    g1 = sp.diff(dyn.xi_dot[3], mu1).subs({**at, phi: c.phi}, simultaneous=True)  # z1_dot / mu1 (27)
    g2 = sp.diff(dyn.xi_dot[4], mu1).subs({**at, phi: c.phi}, simultaneous=True)  # z2_dot / mu1
    zband = N_SIG * clk.sigma * (1 + r_x**2)  # z's noise: x4's or x5's and F's through x1, x2
    lim = MUZ_MAX * r_x * sp.Abs(a.k * sig)
    travel = sp.Eq(a.mode, MODE["TRAVEL"])
    # u of (27) is linear in mu: the hold's part, at the travel's mid-sample phi
    u_hold = sp.diff(dyn.u_of_mu, mu1).subs({**at, phi: phim}, simultaneous=True)
    steps: Steps = [
        *plans["steps"],
        # the closing travel: the unit-input law's travel onto gamma (Case 2 and Case 1 follow)
        (close, _pw((1, _is(unit_input) & travel & (sp.cos(a.target) > HALF) & (r_x > 0)), (0, True))),
        (zfix, _pw((1, _is(unit_input) & travel & (plans["plan_end"] < -HALF) & (r_x > 0)), (0, True))),
        (zsel, _pw((2, _is(zfix) & (plans["plan_d2"] < -HALF)), (1, True))),
        (g1z, _pw((0, ~_is(zfix)), (g2, zsel > 1 + HALF), (g1, True))),
        (jump, _pw((3 * sp.pi * alpha * r_x**3, _is(zfix) | _is(close)), (1, True))),
        (z1w, _pw((z1m - jump * sp.floor(z1m / jump + HALF), _is(zfix) | _is(close)), (0, True))),
        (z1c, _pw((0, ~_is(zfix)), (c.z2, zsel > 1 + HALF), (z1w, True))),
        (zerr, z1c - _clip(z1c, -zband, zband)),
    ]
    # after the z2 phase: the closing travel's hold (derive/digital/_drift.py) ends both z on 0
    # (the angle left floored at 1e-12 rad: the landing sample counts as one, never as 0 / 0)
    close_steps, mu_close = closing_hold(fig, dyn, _is(close), at, c.phi, sp.Max(a.tau * a.k, ANGLE_MIN), a.sign,
                                         (z1w, c.z2), zband, (g1, g2))
    steps += [
        *close_steps,
        (mu_c, mu_close),
        # before it, K_Z of z1 a sample; within MUZ_MAX of the travel (z1_dot / mu1 vanishes at D2,
        # z2_dot / mu1 at D)
        # (not on the samples that land on gamma: z_dot / mu1 vanishes there, and the plan counts them out)
        (muz, _pw((_clip(mu_c, -lim, lim), _is(close) & (sp.Abs(sig) >= sig0)), (0, _is(close)),
                  (-_clip(K_Z * zerr / (g1z * dt), -lim, lim), _is(zfix) & sp.Ne(g1z, 0)), (0, True))),
        *[(uz[i], _pw((muz * u_hold[i], _is(zfix) | _is(close)), (0, True))) for i in range(2)],
    ]
    return steps, uz


def _through_actuator(clk: Clock, a: Active, u) -> tuple[Steps, dict]:
    """What is sent: a known first-order lag T inverted over the sample (the command whose lagged response,
    from the actuator's present output ua, integrates to u dt), then the measured gain and bias
    (u sent = (command - b) / g), clamped to u_max; u = 0 once the run has ended, and from the sample
    whose input would take the state out of the safety ball (K_BALL x the first sample's homogeneous
    size, predicted with the exact hold flow): the run ends DIVERGING before it leaves."""
    m = MEM
    lr, e_lag, clamp, leave = _syms("lagr_ lage_ clamp_ leave_")
    cmd, sent, out, c_out = _syms("cmd1_ cmd2_"), _syms("snt1_ snt2_"), _syms("u1o_ u2o_"), _syms("cout1_ cout2_")
    steps: Steps = [(lr, _pw(((lag / dt) * (1 - sp.exp(-dt / lag)), lag > 0), (0, True))),
                    (e_lag, _pw((sp.exp(-dt / lag), lag > 0), (0, True)))]
    for i in range(2):
        steps += [(cmd[i], (u[i] - lr * m[f"ua{i + 1}"]) / (1 - lr)),
                  (sent[i], (cmd[i] - a.bias[i]) / a.gain[i])]
    big = sp.Max(sp.Abs(sent[0]), sp.Abs(sent[1]))
    # the travel's u at the mid-sample phi can exceed its estimate at phi: clamp what is sent
    steps.append((clamp, _pw((sp.Min(1, u_max / big), (u_max > 0) & (big > u_max)), (1, True))))
    # the constant input the plant receives over the sample (the lag's integral), and where it goes
    held = [(1 - lr) * (a.gain[i] * clamp * sent[i] + a.bias[i]) + lr * m[f"ua{i + 1}"] for i in range(2)]
    xn = hold_flow(clk.xp, held, dt)
    c, sn = sp.cos(clk.theta), sp.sin(clk.theta)
    xbn = (c * xn[0] + sn * xn[1], -sn * xn[0] + c * xn[1], xn[2], c * xn[3] + sn * xn[4], -sn * xn[3] + c * xn[4])
    steps.append((leave, _pw((1, sp.Eq(clk.started, 1) & ~_is(a.term) & _ball(xbn, m["size0"], K_BALL)), (0, True))))
    # a told quantum q (u_min): what is sent is a multiple of q, and the remainder is carried into the
    # next sample (error feedback), so the input integrated over any run of samples errs by at most
    # q/2 dt instead of q/2 dt a sample: a travel's rounding no longer drifts its loop
    quant, carry = _syms("qnt1_ qnt2_"), _syms("car1_ car2_")
    for i in range(2):
        want = clamp * sent[i] + m[f"carry{i + 1}"]
        steps.append((quant[i], _pw((u_min * sp.floor(want / u_min + HALF), u_min > 0), (clamp * sent[i], True))))
    steps += [(out[i], _pw((0, _is(a.term) | _is(leave)), (quant[i], True))) for i in range(2)]
    live = (u_min > 0) & ~_is(a.term) & ~_is(leave)
    steps += [(carry[i], _pw((clamp * sent[i] + m[f"carry{i + 1}"] - quant[i], live), (0, True))) for i in range(2)]
    steps += [(c_out[i], a.gain[i] * out[i] + a.bias[i]) for i in range(2)]
    # the queue holds the constant input (in sent units) with the integral the actuator delivers
    queue = [((1 - lr) * c_out[i] + lr * m[f"ua{i + 1}"] - a.bias[i]) / a.gain[i] for i in range(2)]
    lagged = [c_out[i] + (m[f"ua{i + 1}"] - c_out[i]) * e_lag for i in range(2)]
    return steps, {"u": out, "queue": queue, "lagged": lagged, "leave": leave, "carry": carry}


def _plans(c: Coords, p: Progress, dc: Decision, a: Active) -> dict:
    """The memory of the law's kept choices (plan_end, plan_d2; see _law_with_hysteresis)."""
    m = MEM
    z1_ok, z2_ok, new_mode = dc.z1_ok, dc.z2_ok, dc.mode
    new_cycle = sp.Ne(p.cycle, m["cycle"])
    return {
        "plan_end": _pw((m["plan_end"], ~a.over), (-1, _is(dc.steer1)),
                        (0, new_cycle | z1_ok | _in_modes(new_mode, "Z1_AT_FAR_END", "ENLARGE_R")),
                        # the near and the consistent end are one end when their signs agree: their costs
                        # are then equal but for rounding, which must not pick what is kept (the
                        # consistent plan: its end does not move as psi travels)
                        (2, sp.Ne(c.sym["choice_"], 2) & sp.Eq(c.sym["snear_"], c.sym["scon_"])),
                        (c.sym["choice_"] + 1, True)),
        "plan_d2": _pw((m["plan_d2"], ~a.over), (-1, _is(dc.steer2)),
                       (0, new_cycle | ~z1_ok | z2_ok | _in_modes(new_mode, "Z2_AT_D2", "ENLARGE_R")),
                       (c.sym["grow2_"] + 1, True)),
    }


def _act(c: Coords, p: Progress, clk: Clock, dc: Decision, fig: Figure8, dyn: MuDynamics, tols,
         est: dict) -> tuple[Steps, list[sp.Expr]]:
    """The steps of stage 5 and the step's outputs: u, then the next memory (MEMORY's order)."""
    m = MEM
    steps, a = _active(p, dc, est)
    pe, pd = _syms("plane_ pland_")
    plans = _plans(c, p, dc, a)
    in_steps, inp = _phase_input(c, clk, fig, dyn, a, {"plan_end": pe, "plan_d2": pd, "steps": [
        (pe, plans["plan_end"]), (pd, plans["plan_d2"])]})
    act_steps, act = _through_actuator(clk, a, inp["u"])
    mode_o, status_o = _syms("modeo_ statusf_")
    steps += [*in_steps, *act_steps, (mode_o, _pw((0, _is(a.term) | _is(act["leave"])), (a.mode, True))),
              (status_o, _pw((STATUS["DIVERGING"], _is(act["leave"])), (a.status, True)))]
    first = sp.Eq(clk.started, 0)
    new = {
        "started": sp.Integer(1), "theta": clk.theta, "mode": mode_o, "status": status_o, "cycle": p.cycle,
        "target": a.target, "speed": a.speed, "sign": a.sign, "psi_prev": a.pick(dc.psi0, p.psi_u) + inp["dpsi"],
        "n_changes": m["n_changes"] + _pw((1, sp.Ne(mode_o, m["mode"]) & ~first), (0, True)),
        "size_cycle": _pw((tols.size, first | _is(p.cycle_end)), (m["size_cycle"], True)),
        "k": a.k, "r_max": p.rmax, **plans,
        "cmd": a.pick(0, m["cmd"]) + sp.Abs(inp["sig"]) * dt, "tau0": a.pick(dc.tau0, m["tau0"]),
        "n_phase": a.pick(0, m["n_phase"]) + 1, "n_land": a.pick(0, m["n_land"]) + inp["land"],
        "arrive": a.arrive, "psi_set": a.psi_set, "size0": _pw((tols.size, first), (m["size0"], True)),
        "stall": a.pick(dc.stall, m["stall"]), "n_phases": m["n_phases"] + _pw((1, a.over), (0, True)),
        # the cycle has run a loop (any phase but Case 2 and Case 1)
        "looped": _pw((0, _is(p.cycle_end) | first), (1, ~_in_modes(a.mode, "D_TO_ZERO", "R_TO_ZERO")),
                      (m["looped"], True)),
        "pending": a.pick(dc.pending, m["pending"]), "noise_tau": a.pick(dc.noise_tau, m["noise_tau"]),
        "n_finish": m["n_finish"] + _pw((1, a.over & _is(dc.pending)), (0, True)),
        "n_stop": _pw((0, a.over & ~_is(p.stop)), (m["n_stop"] + 1, a.over), (m["n_stop"], True)),
        "q1_u1": act["queue"][0], "q1_u2": act["queue"][1], "q2_u1": m["q1_u1"], "q2_u2": m["q1_u2"],
        "q3_u1": m["q2_u1"], "q3_u2": m["q2_u2"],
        **{f"dg{i + 1}": a.gain[i] - 1 for i in range(2)}, **{f"b{i + 1}": a.bias[i] for i in range(2)},
        "ua1": act["lagged"][0], "ua2": act["lagged"][1],
        "t_prev": t_in, "x1_prev": X[0], "x2_prev": X[1], **clk.sums,
        "e1_prev": clk.innov[0], "e2_prev": clk.innov[1], "noise_c0": clk.noise[0], "noise_c1": clk.noise[1],
        "carry1": act["carry"][0], "carry2": act["carry"][1],
    }
    return steps, [*act["u"], *(new[n] for n in MEMORY)]
