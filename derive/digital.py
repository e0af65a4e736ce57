"""The switched law as a sampled-data hybrid controller with memory, written once.

``step(x, m) -> (u, m')`` is built here as one SymPy program (assignments + outputs) on
top of the static law of derive/law.py, and emitted like every other generated function:
NumPy (vectorised over a batch of states), CasADi and C, plus a scalar Python kernel
(math module, lazy conditionals) that DigitalController calls once per sample.

Protocol: the plant holds u for dt; the controller is called exactly once per sample.
The memory m (MEMORY fields, all zeros = not started) holds the current phase: its mode,
its target, the sign of its input, its speed factor, whether the sample just applied
was its last one, the unwrapped psi of the previous sample (travels), the pre-rotation
theta fixed at the first sample ((34) when not given), the cycle count.

A phase ends when its own closed-form remaining time (unit inputs) reaches zero, never
by hitting a zero-width set:
  1 d -> 0:      tau = s x2_bar            (u_bar = (0, -s), exact under ZOH)
  2 r -> 0:      tau = s x1_bar            (u_bar = (-s, 0), exact)
  3 z1 far end:  tau = (r* - r)/(C s),     r*^3 = b x4_bar / ((3 pi/2) alpha)
  4 z2 at D2:    tau = -z2 / (g2 s),       g2 = z2_dot/mu1 (derived)
  5 travel:      tau = s (psi_target - psi) / k   (mu1 = 0, mu2 = s k)
  6 exit D:      tau = r_target - cos(gamma_c) x1_bar   (u_bar = (cos gamma_c, 0), exact)
  7 enlarge:     tau = (r_target - r) / |C|
Where less than one sample remains, that sample's input is scaled by tau/dt, so the
set is reached at the sample instant (exactly for the constant-input phases: (1) is
driftless and its flow under constant u is exact). Every phase lasts at least two
samples (its speed factor is min(1, tau0 / (2 dt))), so the mode never changes in two
successive samples. When a phase ends, the static law is asked for the next one with
tolerances scaled to the current homogeneous size of the state (dilation of (1):
weights 1, 1, 2, 3, 3), so that the residual of one cycle is steered by the next: the
error contracts per cycle down to tol. Travels (mu1 = 0) are held at the mid-sample phi
(u follows the loop to second order: z drifts O(h^2 r^3) per loop, h = k dt the angle
per sample), which is what the z tolerance covers.

Measurement noise (issue 9): within a cycle each z is steered at most once (plan_end /
plan_d2 = -1 once its phase has run), every Case 2 is followed by Case 1 (d -> 0), and where a
phase ends the law sees the psi and r = 0 that phase achieved by construction, not the noisy
measurement; the next cycle corrects the residual. The state is then ultimately bounded by
~2 sigma^(1/3) in the homogeneous size (docs/robustness.md).
"""

from __future__ import annotations

import sympy as sp

from derive.codegen.spec import Arg, LazySteps, Spec
from derive.dynamics import MuDynamics
from derive.law import LAW_OUTPUTS, d2_point, direction, eps_phi, eps_r, eps_z, law_program, theta
from derive.model import X, alpha, d, mu1, mu2, phi, r
from derive.transform import Figure8, Inverse, Steps

MEMORY = ("started", "theta", "mode", "done", "cycle", "target", "speed", "final", "psi_prev",
          "sign", "n_changes", "size_cycle", "k", "r_max", "plan_end", "plan_d2")
NM = len(MEMORY)
M = sp.symbols(f"m0:{NM}", real=True)
DIGITAL_OUTPUTS = ("u1", "u2", *(f"m_{name}" for name in MEMORY))

dt, tol, u_max, theta_in, theta_fixed = sp.symbols("dt tol u_max theta_in theta_fixed", real=True)
PARAMS = (alpha, dt, tol, u_max, theta_in, theta_fixed, direction, d2_point)

# design constants of the sampled realisation (each justified in docs/digital.md)
EPS_SNAP = sp.Rational(1, 1000)  # |psi - set| that counts as on the set (arrival error ~ h^3)
KR = sp.Rational(1, 1000)  # eps_r / homogeneous size
Z_DRIFT = 8  # eps_z covers Z_DRIFT h^2 (alpha + alpha^2) r^3: the drift of 4 held quarter loops
KZ = sp.Rational(1, 10**6)  # and a floor KZ size^3 (rounding of the transform)
TOL_FLOOR = sp.Rational(1, 8)  # tolerances never below tol/8: a z or r that small is done
H_RES = sp.Rational(3, 100)  # angle per sample of the travels after the first cycle
K_MAX = 4  # their speed at most 4 rad/s (the first cycle travels at mu2 = +-1, as the paper)


# gamma -> (flag, symbols): steps that only a phase end needs (the scalar kernel guards them)
LAZY: dict[str, tuple[sp.Symbol, set]] = {}


def _pw(*pairs) -> sp.Piecewise:
    return sp.Piecewise(*pairs, evaluate=False)


def _sgn(v):
    return _pw((1, v >= 0), (-1, True))


def _by_mode(mode_sym, table: dict, default):
    return _pw(*[(v, sp.Eq(mode_sym, k)) for k, v in table.items()], (default, True))


def _force_small_test(expr, z, flag, small_value: bool):
    """Force the law's tests of |z| against eps_z while flag = 1: the tests |z| <= eps_z ("z is
    small") become small_value, the tests |z| > eps_z its negation; flag = 0 leaves them as they are."""
    a = sp.Abs(z)
    on, off = flag > sp.Rational(1, 2), flag < sp.Rational(1, 2)

    def rep(rel):
        lhs, rhs = rel.lhs, rel.rhs
        if {lhs, rhs} != {a, eps_z}:
            return rel
        small = (isinstance(rel, (sp.LessThan, sp.StrictLessThan)) and lhs == a) or \
                (isinstance(rel, (sp.GreaterThan, sp.StrictGreaterThan)) and rhs == a)
        if small == small_value:  # the test that flag = 1 makes true
            return sp.Or(rel, on)
        return sp.And(rel, off)

    return expr.replace(lambda e: isinstance(e, sp.core.relational.Relational), rep)


def _hold_not_ok(expr, z, need):
    """The law's tests |z| <= eps_z (z steered) made false, |z| > eps_z made true, while need = 1."""
    return _force_small_test(expr, z, need, False)


def _hold_ok(expr, z, steered):
    """The law's tests |z| <= eps_z made true, |z| > eps_z made false, while steered = 1."""
    return _force_small_test(expr, z, steered, True)


def _wrap(a):
    """a in (-pi, pi] (atan2 exists in every backend)."""
    return sp.atan2(sp.sin(a), sp.cos(a))


def digital_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """Assignments and outputs (DIGITAL_OUTPUTS) of one controller step, for fig's gamma."""
    law_steps, law_out = law_program(fig, inv, dyn)
    names = [str(s) for s, _ in law_steps]
    sym = {str(s): s for s, _ in law_steps}
    xb = [sym[f"xb{k}"] for k in range(1, 6)]
    r_x, d_x, ph, z2_x = sym["r_"], sym["d_"], sym["phi_"], sym["z2_"]
    gc = fig.gamma_c
    cg = sp.cos(gc)
    k4 = sp.Rational(3, 2) * sp.pi * alpha  # |x4 - z1| / r^3 at the far end (derived, see law.py)
    g = [sp.diff(e, mu1) for e in dyn.xi_dot]
    g2_d2 = g[4].subs(phi, gc + sp.pi / 2)  # z2_dot/mu1 at D2 (-(16/3) alpha^2 r^2 at both points)

    (started, theta_m, mode_m, done_m, cycle_m, target_m, speed_m, final_m, psi_prev_m, sign_m,
     nch_m, size_c_m, k_m, rmax_m, plan1_m, plan2_m) = M
    th, started_b = sp.symbols("th_ started_b_", real=True)
    pre: Steps = [
        (started_b, _pw((1, started > sp.Rational(1, 2)), (0, True))),
        # (34) at the first sample unless theta is given; 0 where x1 = x2 = 0
        (th, _pw((theta_m, sp.Eq(started_b, 1)), (theta_in, theta_fixed > sp.Rational(1, 2)),
                 (sp.atan2(X[1], X[0]), (X[0] ** 2 + X[1] ** 2) > 0), (0, True))),
    ]
    law_steps = [(s, e.subs(theta, th)) for s, e in law_steps]
    law_out = [e.subs(theta, th) for e in law_out]
    i_psi = names.index("psi_")  # xb, r, d, phi, z of the measured state come before psi_

    (size, xinf, done_b, tau_c, psi_u, over, cycle_n, kk, h_ang, e_phi, e_r, e_z, rmax_n, loop) = sp.symbols(
        "size_ xinf_ done_b_ tauc_ psiu_ over_ cyclen_ kk_ hang_ ephi_ er_ ez_ rmaxn_ loop_", real=True)
    C = sp.cos(ph)
    rstar_c = sp.cbrt(sp.Max(target_m * xb[3], 0) / k4)  # target_m holds the branch b
    mid: Steps = [
        (xinf, sp.Max(*[sp.Abs(v) for v in X])),
        (done_b, _pw((1, (done_m > sp.Rational(1, 2)) | (xinf <= tol)), (0, True))),
        # psi of the previous sample, continued across the branch cut (travels)
        (psi_u, psi_prev_m + _wrap(ph - gc - psi_prev_m)),
        # remaining time of the current phase at unit speed (closed forms, see module doc)
        (tau_c, _by_mode(mode_m, {
            1: sign_m * xb[1],
            2: sign_m * xb[0],
            3: (rstar_c - r_x) / (C * sign_m),
            4: -z2_x / (g2_d2.subs(r, r_x) * sign_m),
            5: sign_m * (target_m - psi_u) / k_m,
            6: target_m - cg * xb[0],
            7: (target_m - r_x) / sp.Abs(C),
        }, 0)),
        (over, _pw((1, sp.Eq(started_b, 0) | (final_m > sp.Rational(1, 2)) | (tau_c <= 0)), (0, True))),
        # a cycle ends with Case 2 or Case 1; the travels of later cycles are faster
        (cycle_n, _pw((cycle_m + 1, sp.Eq(started_b, 0) | ((over > sp.Rational(1, 2))
                                                           & (sp.Eq(mode_m, 1) | sp.Eq(mode_m, 2)))),
                      (cycle_m, True))),
        (kk, _pw((1, cycle_n <= 1), (sp.Min(K_MAX, H_RES / dt), True))),
        # the largest loop of this cycle: the z errors of its travels persist until steered
        (rmax_n, _pw((r_x, sp.Ne(cycle_n, cycle_m)), (sp.Max(rmax_m, r_x), True))),
    ]
    # evaluated only where a phase ends (the scalar kernel skips them on the other samples)
    mid_lazy: Steps = [
        (size, sp.Max(sp.Abs(xb[0]), sp.Abs(xb[1]), sp.sqrt(sp.Abs(xb[2])), sp.cbrt(sp.Abs(xb[3])),
                      sp.cbrt(sp.Abs(xb[4])))),
        # the size the tolerances follow: the loop (and z2), not the offset d, which no travel
        # drifts, nor z1, which jumps by 3 pi alpha r^3 across the branch cut at the far end
        (loop, sp.Max(rmax_n, sp.cbrt(sp.Abs(z2_x)))),
        (h_ang, kk * dt),
        (e_phi, EPS_SNAP),
        # after Case 2 or Case 1 the state is at r = 0 by construction (and d = 0 after Case 1):
        # the law's r test is held true there, since the noise on x1, x3 can exceed any eps_r of
        # a small loop and the law would then steer a loop whose phi is the noise's
        (e_r, _pw((sp.Float(1e300), sp.Eq(started_b, 1) & (sp.Eq(mode_m, 1) | sp.Eq(mode_m, 2))),
                  (sp.Max(KR * loop, TOL_FLOOR * tol), True))),
        (e_z, sp.Max((Z_DRIFT * h_ang**2 * (alpha + alpha**2) + KZ) * loop**3, TOL_FLOOR * tol)),
    ]
    # hysteresis on z = 0: a z found not steered at one decision of a cycle stays "not steered"
    # until its phase has run (3 or 7 for z1; 4 or 7 for z2), so that the drift of the sampled
    # travels cannot move a z that sits at the tolerance back and forth across it
    need1, need2 = sp.symbols("need1_ need2_", real=True)
    mid_lazy += [(need1, _pw((1, (plan1_m > sp.Rational(1, 2)) & sp.Eq(cycle_n, cycle_m)), (0, True))),
                 (need2, _pw((1, (plan2_m > sp.Rational(1, 2)) & sp.Eq(cycle_n, cycle_m)), (0, True)))]
    # and the other side of the hysteresis (robustness to measurement noise, issue 9): within a
    # cycle each z is steered at most once. Once its phase (3 for z1, 4 for z2) has run, it counts
    # as steered for the rest of the cycle whatever its measured residual (which carries the noise
    # of x4, x5 and may never fall inside the loop-sized tolerance); the next cycle, at the
    # residual's size, corrects what noise and hold errors left. Memory: plan_end / plan_d2 = -1.
    # z1's phase at the far end moves z2 (dz2 = c (r*^3 - r^3)), so it clears z2's mark.
    steer1, steer2 = sp.symbols("steer1_ steer2_", real=True)
    same_cycle = sp.Eq(cycle_n, cycle_m) & sp.Eq(started_b, 1)
    mid_lazy += [(steer1, _pw((1, same_cycle & ((plan1_m < -sp.Rational(1, 2)) | sp.Eq(mode_m, 3))), (0, True))),
                 (steer2, _pw((1, same_cycle & (((plan2_m < -sp.Rational(1, 2)) & sp.Ne(mode_m, 3))
                                                | sp.Eq(mode_m, 4))), (0, True)))]
    law_steps = [(s, _hold_not_ok(_hold_not_ok(e, sym["z1eff_"], need1), z2_x, need2)) for s, e in law_steps]
    law_steps = [(s, _hold_ok(_hold_ok(e, sym["z1eff_"], steer1), z2_x, steer2)) for s, e in law_steps]
    # where a phase ends, the law sees psi where that phase put it (its closed-form arrival), not
    # the measured psi, whose noise sigma/r can exceed eps_phi: a travel ends at its target, a
    # mu1 phase (3, 4, 7: phi constant) where it started, exit from D on phi = gamma
    psi_held = _pw((_wrap(target_m), sp.Eq(mode_m, 5)), (0, sp.Eq(mode_m, 6)),
                   (_wrap(psi_prev_m), sp.Eq(mode_m, 3) | sp.Eq(mode_m, 4) | sp.Eq(mode_m, 7)),
                   (ph - gc, True))
    law_steps = [(s, _pw((psi_held, sp.Eq(started_b, 1)), (e, True)) if str(s) == "psi_" else e)
                 for s, e in law_steps]
    law_steps = [(s, e.subs({eps_phi: e_phi, eps_r: e_r, eps_z: e_z})) for s, e in law_steps]
    # hysteresis on the law's two cost choices (which end of D1 or enlarge first; enlarge for z2
    # or not): the costs can tie, and the drift of a sampled travel must not flip the plan back
    # and forth. A choice is kept from the decision that made it until its action phase starts.
    half = sp.Rational(1, 2)
    # (memory, cost of the "enlarge" option, its memory value): a kept "enlarge" needs a finite cost
    lock = {"choice_": (plan1_m, sym["costg_"], 3), "grow2_": (plan2_m, sym["costgd_"], 2)}
    law_steps = [(s, _pw((lock[str(s)][0] - 1, (lock[str(s)][0] > half) & sp.Eq(cycle_n, cycle_m)
                          & ((lock[str(s)][0] < lock[str(s)][2] - half) | (lock[str(s)][1] < sp.Float(1e300)))),
                         (e, True)))
                 if str(s) in lock else (s, e) for s, e in law_steps]
    law_out = [e.subs({eps_phi: e_phi, eps_r: e_r, eps_z: e_z}) for e in law_out]
    lo = dict(zip(LAW_OUTPUTS, law_out, strict=True))
    law_mode, law_mu1, law_mu2 = sym["mode_"], sym["mu1_"], sym["mu2_"]

    (new_mode, new_sign, psi0, new_target, tau0, mode_a, sign_a, target_a, tau_a, speed_a, k_a,
     ub1u, ub2u, umag, sig0, fin, sig, dpsi, phim, ub1, ub2, u1o, u2o, psi_store, u1r, u2r, clamp,
     fin2) = sp.symbols(
        "nmode_ nsign_ psi0_ ntarget_ tau0_ modea_ signa_ targeta_ taua_ speeda_ ka_ ub1u_ ub2u_ "
        "umag_ sig0_ fin_ sig_ dpsi_ phim_ ubf1_ ubf2_ u1o_ u2o_ psist_ u1r_ u2r_ clamp_ fin2_", real=True)
    half_pi = sp.pi / 2

    def next_set(p, s):
        """The next multiple of pi/2 strictly beyond p + s EPS_SNAP in the direction s."""
        q = (p + s * 2 * EPS_SNAP) / half_pi
        return _pw(((sp.floor(q) + 1) * half_pi, s > 0), ((sp.ceiling(q) - 1) * half_pi, True))

    u_mu = dyn.u_of_mu
    u_const = u_mu.subs({r: r_x, d: d_x, phi: ph, mu1: sign_m, mu2: 0})
    dec: Steps = [
        # the law's tolerances follow the cycle's loop, so it can call a state "origin" that is
        # not within tol yet: then remove x1_bar (Case 2 on the radial segment), then x2_bar (Case 1),
        # exactly, and the next cycle's tolerances follow the residual
        # and every Case 2 is followed by Case 1: the offset d is removed at the end of every cycle
        # (at r = 0, d moves alone), never carried into the next, whose z the noise may keep
        # outside the law's tolerance
        (new_mode, _pw((1, sp.Eq(mode_m, 2) & sp.Eq(started_b, 1) & (sp.Abs(xb[1]) > TOL_FLOOR * tol)),
                       (2, sp.Eq(law_mode, 0) & (sp.Abs(xb[0]) > TOL_FLOOR * tol)),
                       (1, sp.Eq(law_mode, 0) & (sp.Abs(xb[1]) > TOL_FLOOR * tol)),
                       (6, sp.Eq(law_mode, 0)), (law_mode, True))),
        (psi0, lo["psi"]),
        (new_sign, _by_mode(new_mode, {1: _sgn(xb[1]), 2: _sgn(xb[0]), 3: law_mu1, 4: law_mu1, 5: law_mu2,
                                       7: law_mu1}, 1)),
        (new_target, _by_mode(new_mode, {3: sym["branch_"], 5: next_set(psi0, new_sign),
                                         6: lo["r_target"], 7: lo["r_target"]}, 0)),
        (tau0, _by_mode(new_mode, {
            1: sp.Abs(xb[1]), 2: sp.Abs(xb[0]),
            3: (sp.cbrt(sp.Max(new_target * xb[3], 0) / k4) - r_x) / (C * new_sign),
            4: -z2_x / (g2_d2.subs(r, r_x) * new_sign),
            5: new_sign * (new_target - psi0) / kk,
            6: new_target - cg * xb[0],
            7: (new_target - r_x) / sp.Abs(C)}, 0)),
        # the active phase: a new one where the last ended, else the current one
    ]
    dec2: Steps = [
        (mode_a, _pw((new_mode, over > sp.Rational(1, 2)), (mode_m, True))),
        (sign_a, _pw((new_sign, over > sp.Rational(1, 2)), (sign_m, True))),
        (target_a, _pw((new_target, over > sp.Rational(1, 2)), (target_m, True))),
        (tau_a, _pw((tau0, over > sp.Rational(1, 2)), (tau_c, True))),
        (k_a, _pw((kk, over > sp.Rational(1, 2)), (k_m, True))),
        # at least two samples per phase: no mode change in two successive samples
        (speed_a, _pw((sp.Min(1, sp.Max(tau0, 0) / (2 * dt)), over > sp.Rational(1, 2)), (speed_m, True))),
        # psi is held through the mu1 phases (phi does not move), measured (continued) in travels
        (psi_store, _pw((psi0, over > sp.Rational(1, 2)), (psi_u, sp.Eq(mode_m, 5)), (psi_prev_m, True))),
    ]
    # unit-speed input of the active phase, in the pre-rotated frame (travel: at phi)
    u_const_a = u_mu.subs({r: r_x, d: d_x, phi: ph, mu1: sign_a, mu2: 0})
    u_trav_unit = u_mu.subs({r: r_x, d: d_x, phi: ph, mu1: 0, mu2: sign_a * k_a})
    ub_unit = [_by_mode(mode_a, {1: 0, 2: -sign_a, 5: u_trav_unit[0], 6: cg}, u_const_a[0]),
               _by_mode(mode_a, {1: -sign_a, 2: 0, 5: u_trav_unit[1], 6: 0}, u_const_a[1])]
    dec2 += [
        (ub1u, ub_unit[0]), (ub2u, ub_unit[1]),
        # |u_i| of (1), i.e. after the rotation (39)
        (umag, sp.Max(sp.Abs(sp.cos(th) * ub1u - sp.sin(th) * ub2u), sp.Abs(sp.sin(th) * ub1u + sp.cos(th) * ub2u))),
        # |u_i| <= u_max (0: no limit) by slowing the phase down ((1) is driftless), per sample
        (sig0, _pw((sp.Min(speed_a, u_max / umag), (u_max > 0) & (umag > 0)), (speed_a, True))),
        (fin, _pw((1, tau_a <= sig0 * dt * (1 + sp.Rational(1, 10**9))), (0, True))),
        (sig, _pw((sp.Max(tau_a, 0) / dt, sp.Eq(fin, 1)), (sig0, True))),
        (dpsi, _pw((sign_a * k_a * sig * dt, sp.Eq(mode_a, 5)), (0, True))),
        (phim, ph + dpsi / 2),  # travels: (27) at the mid-sample phi
        (ub1, _by_mode(mode_a, {5: u_mu[0].subs({r: r_x, d: d_x, phi: phim, mu1: 0, mu2: sign_a * k_a * sig})},
                       sig * ub1u)),
        (ub2, _by_mode(mode_a, {5: u_mu[1].subs({r: r_x, d: d_x, phi: phim, mu1: 0, mu2: sign_a * k_a * sig})},
                       sig * ub2u)),
        (u1r, sp.cos(th) * ub1 - sp.sin(th) * ub2),  # (39)
        (u2r, sp.sin(th) * ub1 + sp.cos(th) * ub2),
        # the travel's u at the mid-sample phi can exceed its estimate at phi: clamp what is sent,
        # and the phase then goes on (its remaining time is measured again at the next sample)
        (clamp, _pw((sp.Min(1, u_max / sp.Max(sp.Abs(u1r), sp.Abs(u2r))),
                     (u_max > 0) & (sp.Max(sp.Abs(u1r), sp.Abs(u2r)) > u_max)), (1, True))),
        (fin2, _pw((0, clamp < 1), (fin, True))),
        (u1o, _pw((0, sp.Eq(done_b, 1)), (clamp * u1r, True))),
        (u2o, _pw((0, sp.Eq(done_b, 1)), (clamp * u2r, True))),
    ]
    _ = u_const
    is_done = sp.Eq(done_b, 1)
    z1_ok = ((sp.Abs(sym["z1eff_"]) <= e_z) | (steer1 > half)) & (need1 < half)
    z2_ok = ((sp.Abs(z2_x) <= e_z) | (steer2 > half)) & (need2 < half)
    mode_out = sp.Symbol("modeo_", real=True)
    dec2.append((mode_out, _pw((0, is_done), (mode_a, True))))
    outputs = [
        u1o, u2o,
        sp.Integer(1),  # started
        th,
        mode_out,
        done_b,
        _pw((cycle_m, is_done), (cycle_n, True)),
        _pw((target_m, is_done), (target_a, True)),
        _pw((speed_m, is_done), (speed_a, True)),
        _pw((0, is_done), (fin2, True)),
        _pw((psi_prev_m, is_done), (psi_store + dpsi, True)),
        _pw((sign_m, is_done), (sign_a, True)),
        nch_m + _pw((1, sp.Ne(mode_out, mode_m) & sp.Eq(started_b, 1)), (0, True)),
        _pw((size, sp.Eq(started_b, 0) | ((over > sp.Rational(1, 2)) & sp.Ne(cycle_n, cycle_m))),
            (size_c_m, True)),
        _pw((k_m, is_done), (k_a, True)),
        _pw((rmax_m, is_done), (rmax_n, True)),
        _pw((plan1_m, is_done | (over < half)), (-1, steer1 > half),
            (0, sp.Ne(cycle_n, cycle_m) | z1_ok | sp.Eq(new_mode, 3) | sp.Eq(new_mode, 7)),
            (sym["choice_"] + 1, True)),
        _pw((plan2_m, is_done | (over < half)), (-1, steer2 > half),
            (0, sp.Ne(cycle_n, cycle_m) | ~z1_ok | z2_ok | sp.Eq(new_mode, 4) | sp.Eq(new_mode, 7)),
            (sym["grow2_"] + 1, True)),
    ]
    lazy = mid_lazy + law_steps[i_psi:] + dec
    steps = pre + law_steps[:i_psi] + mid + lazy + dec2
    LAZY[fig.gamma_key] = (over, {s for s, _ in lazy})
    return steps, outputs


def digital_specs(figs, invs, dyns) -> list:
    """The controller step for both gamma: crosschain_digital_step_g0 / _gpi."""
    args = [Arg("x", X, "measured state (x1, ..., x5) of (1)"),
            Arg("m", M, f"controller memory ({', '.join(MEMORY)}); all zeros = not started"),
            Arg("alpha", (alpha,), "aspect ratio alpha > 0 of the loop (14)", vector=False),
            Arg("dt", (dt,), "sampling period > 0 (u is held for dt)", vector=False),
            Arg("tol", (tol,), "done once max|x_i| <= tol; u = 0 from then on", vector=False),
            Arg("u_max", (u_max,), "|u_i| <= u_max by slowing down; 0: no limit", vector=False),
            Arg("theta", (theta_in,), "pre-rotation angle, used when theta_fixed = 1", vector=False),
            Arg("theta_fixed", (theta_fixed,), "1: use theta; 0: (34) from the first sample", vector=False),
            Arg("direction", (direction,), "plan input of the law (see crosschain_law_*)", vector=False),
            Arg("d2_point", (d2_point,), "plan input of the law (see crosschain_law_*)", vector=False)]
    out = []
    for g, k in (("0", "g0"), ("pi", "gpi")):
        steps, outputs = digital_program(figs[g], invs[g], dyns[g])
        out.append(Spec(f"crosschain_digital_step_{k}", args, outputs, (len(outputs),),
                        f"One sample of the digital controller (Section III-D as a sampled-data hybrid "
                        f"controller with memory), gamma = {g}.", "(" + ", ".join(DIGITAL_OUTPUTS) + ")",
                        singular=True, steps=steps, lazy=LazySteps(LAZY[g][0], frozenset(LAZY[g][1]))))
    return out
