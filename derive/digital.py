"""The switched law as a sampled-data hybrid controller with memory, written once.

``step(x, m, t) -> (u, m')`` is built here as one SymPy program (assignments + outputs) on
top of the static law of derive/law.py, and emitted like every other generated function:
NumPy (vectorised over a batch of states), CasADi and C, plus a scalar Python kernel
(math module, lazy conditionals) that DigitalController calls once per sample.

Protocol: the controller is called once per sample with the measured state x and its time
stamp t; the input it returns is applied ``delay`` samples later and held for one sample. The
memory m (MEMORY fields, all zeros = not started) holds the current phase, the inputs in
flight, the pre-rotation theta fixed at the first sample ((34) when not given), the cycle
count and the status.

The program is five stages, each a function below returning its assignments and a small
dataclass of the symbols later stages use:

1. ``_clock``: the hold time of the last sample (time stamps) and the state at the instant
   the new input starts, predicted from x with the exact hold flow of the inputs in flight
   (for a held u the flow of (1) is exactly x + h f(x, u)).
2. the law's coordinates (r, d, phi, z) of that state (derive/law.py).
3. ``_progress``: the phase's remaining time in closed form from the measured state, the
   and whether the phase is over:
   arrived (within its arrival tolerance), out of landing samples, or stopped by a watchdog
   (measured progress below a fraction of the commanded one, a mu1 phase off its set, the
   state out of the cycle's ball). Nothing the memory holds overrides the measured state.
4. ``_decide`` (only where a phase is over): the static law at the measured state with the
   cycle's tolerances and its hysteresis, the next phase, the cycle accounting and the
   status (reached / stalled / diverging / exhausted).
5. ``_act``: the input of the active phase, scaled to land on its set,
   never below the actuator's smallest input, within u_max.

Remaining times (unit inputs; tau < 0 means the set was passed and the input reverses):
  1 d -> 0:      tau = s x2_bar            (u_bar = (0, -s), exact under ZOH)
  2 r -> 0:      tau = s x1_bar            (u_bar = (-s, 0), exact)
  3 z1 far end:  tau = (r* - r)/(C s),     r*^3 = b x4_bar / ((3 pi/2) alpha)
  4 z2 at D2:    tau = -z2 / (g2 s),       g2 = z2_dot/mu1 (derived)
  5 travel:      tau = s (psi_target - psi) / k   (mu1 = 0, mu2 = s k)
  6 exit D:      tau = r_target - cos(gamma_c) x1_bar   (u_bar = (cos gamma_c, 0), exact)
  7 enlarge:     tau = (r_target - r) / |C|
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from derive.codegen.spec import Arg, LazySteps, Spec
from derive.dynamics import MuDynamics
from derive.law import LAW_OUTPUTS, Mode, d2_point, direction, eps_phi, eps_r, eps_z, law_program, theta
from derive.model import X, alpha, d, f, mu1, mu2, phi, r, u1, u2
from derive.transform import Figure8, Inverse, Steps

MEMORY = ("started", "theta", "mode", "status", "cycle", "target", "speed", "sign", "psi_prev", "n_changes",
          "size_cycle", "k", "r_max", "plan_end", "plan_d2", "cmd", "tau0",
          "n_phase", "n_land", "arrive", "psi_set", "size0", "stall", "n_phases", "q1_u1", "q1_u2", "q2_u1",
          "q2_u2", "q3_u1", "q3_u2", "t_prev", "x1_prev", "x2_prev", "saa1", "sa1", "s111", "sxa1", "sx1", "saa2", "sa2",
          "s112", "sxa2", "sx2", "see1", "see2", "n_samp", "ua1", "ua2", "dg1", "b1", "dg2", "b2", "looped", "pending", "n_finish", "noise_tau",
          "e1_prev", "e2_prev", "noise_c0", "noise_c1", "n_stop")
NM = len(MEMORY)
M = sp.symbols(f"m0:{NM}", real=True)
MEM = dict(zip(MEMORY, M, strict=True))
DIGITAL_OUTPUTS = ("u1", "u2", *(f"m_{name}" for name in MEMORY))
MODE = {m.name: int(m) for m in Mode}  # the law's mode values by name (derive/law.py MODE_TABLE)
# the controller's status (memory field "status"): value, name, meaning; 0 runs, every other ends the run
STATUS_TABLE = (
    (0, "RUNNING", "running"),
    (1, "REACHED", "max|x_i| <= tol measured"),
    (2, "STALLED", "the residual stopped contracting from cycle to cycle"),
    (3, "DIVERGING", "the state left the ball of the first sample"),
    (4, "EXHAUSTED", "the limit of cycles or phases was reached without reaching tol"),
    (5, "BOUNDED", "within what the measurement noise or the input quantum resolves, which is above tol"),
)
STATUS = {row[1]: row[0] for row in STATUS_TABLE}
# the paper's law travels its loop at |mu2| = 1 rad/s; a held travel needs at most 0.2 rad per sample
# (8 samples a quarter loop) to follow it: the largest sample time served
DT_MAX = 0.2
MAX_DELAY = 2  # samples of delay the prediction covers
# module-level constants of generated/digital_scalar.py (the runtime names its memory, status and limits)
DIGITAL_CONSTANTS = {
    "MEMORY": (MEMORY, "fields of the digital controller's memory vector"),
    "OUTPUTS": (DIGITAL_OUTPUTS, "order of the outputs of crosschain_digital_step_*"),
    "STATUS_TABLE": (STATUS_TABLE, "the digital controller's status: (value, name, meaning); 0 runs"),
    "LIMITS": ((("dt_max", DT_MAX), ("max_delay", MAX_DELAY)), "the largest sample time (s) and delay (samples) served"),
}

t_in, dt, tol, u_max, u_min, theta_in, theta_fixed, delay, lag = sp.symbols(
    "t dt tol u_max u_min theta_in theta_fixed delay lag", real=True)
PARAMS = (alpha, dt, tol, u_max, u_min, theta_in, theta_fixed, direction, d2_point, delay, lag)

# design constants of the sampled realisation (each justified in docs/digital.md)
EPS_SNAP = sp.Rational(1, 1000)  # |psi - set| that the law counts as on the set
EPS_ARRIVE = sp.Rational(1, 8000)  # a travel has arrived within EPS_SNAP/8 of its set
ARR_REL = sp.Rational(1, 1000)  # exit D / enlarge: r within 1e-3 of the phase's length
N_LAND = 4  # landing samples (each scaled by the measured remaining time) before a phase ends regardless
KR = sp.Rational(1, 1000)  # eps_r / homogeneous size
Z_DRIFT = 8  # eps_z covers Z_DRIFT h^2 (alpha + alpha^2) r^3: the drift of 4 held quarter loops
KZ = sp.Rational(1, 10**6)  # and a floor KZ size^3 (rounding of the transform)
TOL_FLOOR = sp.Rational(1, 8)  # tolerances never below tol/8: a z or r that small is done
H_RES = sp.Rational(1, 10)  # angle per sample of the travels after the first cycle
K_MAX = 4  # their speed at most 4 rad/s (the first cycle travels at mu2 = +-1, as the paper)
WATCHDOG = sp.Rational(2, 5)  # a phase whose measured progress is < 0.4 x the commanded one ends
DRIFT_MAX = sp.Rational(1, 20)  # a mu1 phase whose psi left its set by 0.05 rad ends
K_HOLD = sp.Rational(1, 2)  # mu1 phases hold psi on their set: mu2 = -K_HOLD (psi - set)/dt
HOLD_MAX = 1  # at most 1 rad/s
K_BALL = 16  # the state never leaves K_BALL x the homogeneous size of the cycle start / first sample (the law's own excursion reaches 8.6 x on [-2, 2]^5)
CONTRACT = sp.Rational(9, 10)  # a cycle that starts above 0.9 x the previous start did not contract
N_STALL = 3  # three such cycles in a row: STALLED
N_FINISH = 4  # phases allowed to close the loop before a run ends without tol
N_STOP = 6  # a cycle whose phases are stopped by the watchdog 6 times in a row ends (and did not contract)
CYCLES_MAX = 60  # EXHAUSTED after this many cycles
PHASES_MAX = 1500  # or this many phases
W_PRIOR = sp.Rational(1, 10)  # the gain estimate's prior: gain 1, worth one sample at |u_i| = 0.1
GAIN_MIN, GAIN_MAX = sp.Rational(1, 2), 2
BIAS_MAX = sp.Rational(1, 10)  # |b| <= 0.1 (a larger bias is no actuator the law can steer with)
BIAS_SIGNIFICANT = 4  # a measured bias is used once it exceeds 4 standard errors (6e-5 false alarms a sample)
N_NOISE = 200  # samples: the measurement-noise estimate forgets with this time constant
ARR_SIG = 2  # a phase arrives within 2 sigma of its remaining time's noise
N_SIG = 6  # no decision finer than N_SIG x the measured noise (the max of 5 Gaussians over 1e4 samples ~ 4.7)
PHI_TOL_MAX = sp.pi / 8  # the law's psi tolerance, widened by the noise on small loops, at most pi/8
HALF = sp.Rational(1, 2)

# gamma -> (flag, symbols): steps that only a phase end needs (the scalar kernel guards them)
LAZY: dict[str, tuple[sp.Symbol, set]] = {}


def _pw(*pairs) -> sp.Piecewise:
    return sp.Piecewise(*pairs, evaluate=False)


def _sgn(v):
    return _pw((1, v >= 0), (-1, True))


def _is(v) -> sp.Basic:
    """A 0/1 flag as a condition."""
    return v > HALF


def _by_mode(mode_sym, table: dict, default):
    return _pw(*[(v, sp.Eq(mode_sym, MODE[k])) for k, v in table.items()], (default, True))


def _in_modes(mode_sym, *names) -> sp.Basic:
    return sp.Or(*[sp.Eq(mode_sym, MODE[n]) for n in names])


def _clip(v, lo, hi):
    return sp.Max(lo, sp.Min(hi, v))


def _wrap(a):
    """a in (-pi, pi] (atan2 exists in every backend)."""
    return sp.atan2(sp.sin(a), sp.cos(a))


def _syms(names: str) -> tuple[sp.Symbol, ...]:
    return sp.symbols(names, real=True)


def _force_small_test(expr, z, flag, small_value: bool):
    """Force the law's tests of |z| against eps_z while flag = 1: the tests |z| <= eps_z ("z is
    small") become small_value, the tests |z| > eps_z its negation; flag = 0 leaves them as they are."""
    a = sp.Abs(z)
    on, off = flag > HALF, flag < HALF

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


def hold_flow(x, u, h) -> list[sp.Expr]:
    """The exact flow of (1) for a held input u over h: x + h f(x, u) ((1) is affine in t then)."""
    sub = {**dict(zip(X, x, strict=True)), u1: u[0], u2: u[1]}
    return [x[i] + h * f[i].subs(sub, simultaneous=True) for i in range(5)]


# --- stage 1: the clock, the actuator and the state at the instant the new input starts -----

@dataclass(frozen=True)
class Clock:
    started: sp.Symbol  # 1 after the first sample
    h_prev: sp.Symbol  # the measured hold time of the last sample (dt before the first)
    xp: tuple[sp.Symbol, ...]  # the state when the new input starts: x advanced over the inputs in flight
    theta: sp.Symbol  # the pre-rotation in use
    gain: tuple[sp.Symbol, sp.Symbol]  # the measured actuator: u applied = gain u sent + bias
    bias: tuple[sp.Symbol, sp.Symbol]
    sums: dict  # the least-squares sums behind them, by memory field
    innov: tuple[sp.Symbol, sp.Symbol]  # x1, x2 measured minus predicted from the last sample
    noise: tuple[sp.Symbol, sp.Symbol]  # the innovations' variance and lag-1 covariance
    sigma: sp.Symbol  # the measured noise (standard deviation)


def _actuator_sums(started, h_prev, applied) -> tuple[Steps, tuple, dict]:
    """The sums of the actuator's least squares (see :func:`_actuator_estimate`), one sample more."""
    m = MEM
    on = sp.Eq(started, 1)
    steps: Steps = []
    sums, weights = {}, []
    for i in (1, 2):
        w = sp.Symbol(f"wgt{i}_", real=True)
        a, dx = applied[i - 1], X[i - 1] - m[f"x{i}_prev"]
        steps.append((w, 1 / (a**2 + W_PRIOR**2)))
        for name, inc in (("saa", (a * h_prev) ** 2), ("sa", a * h_prev**2), ("s11", h_prev**2),
                          ("sxa", dx * a * h_prev), ("sx", dx * h_prev)):
            sym = sp.Symbol(f"{name}{i}n_", real=True)
            steps.append((sym, _pw((m[f"{name}{i}"] + w * inc, on), (0, True))))
            sums[f"{name}{i}"] = sym
        weights.append(w)
    return steps, tuple(weights), sums


def _actuator_estimate(sums: dict) -> tuple[Steps, dict]:
    """The actuator's gains and biases, measured: over the last sample x1, x2 moved by (g_i a_i + b_i) h
    exactly ((1): x1' = u1, x2' = u2), a the input sent ``delay`` samples before it.

    Weighted least squares over the whole run (an actuator's gain and bias are constants, and the
    small inputs of the last cycles carry too little information to replace what the first cycle
    measured), each sample weighted by 1 / (a^2 + W_PRIOR^2): an untold jitter of the hold time errs
    in proportion to a, so the small inputs say most about b. The prior (g, b) = (1, 0) weighs half a
    sample. A bias is used once it is beyond BIAS_SIGNIFICANT of its standard errors (from the
    weighted mean square innovation of the run): under noise or untold jitter it stays 0. Solved where a
    phase ends (the lazy block); memory keeps g - 1 and b, so that a zero memory is the prior.
    """
    m = MEM
    prior = dt**2 / 2
    steps: Steps = []
    out = {}
    for i in (1, 2):
        saa, sa, s11, sxa, sx = (sums[f"{n}{i}"] for n in ("saa", "sa", "s11", "sxa", "sx"))
        det, g, b, se, bu = _syms(f"det{i}_ g{i}h_ braw{i}_ se{i}_ b{i}h_")
        steps += [
            (det, (saa + prior) * (s11 + prior) - sa**2),
            (g, _clip(((sxa + prior) * (s11 + prior) - sa * sx) / det, GAIN_MIN, GAIN_MAX)),
            (b, ((saa + prior) * sx - sa * (sxa + prior)) / det),
            (se, sp.sqrt(m[f"see{i}"] / sp.Max(m["n_samp"], 1) * (saa + prior) / det)),
            (bu, _pw((_clip(b, -BIAS_MAX, BIAS_MAX), sp.Abs(b) > BIAS_SIGNIFICANT * se), (0, True))),
        ]
        out[f"dg{i}"], out[f"b{i}"] = g - 1, bu
    return steps, out


def _noise(started, h_prev, applied, gain, bias, weights) -> tuple[Steps, tuple, tuple, sp.Symbol, dict]:
    """The measurement noise, measured: x1 and x2 follow x_k = x_{k-1} + (g a + b) h exactly, so the
    innovations e_k = n_k - n_{k-1} + w_k of white noise n and a white disturbance w (untold jitter)
    have c0 = E[e_k^2] = 2 sigma^2 + E[w^2] and c1 = E[e_k e_{k-1}] = -sigma^2, while gain, bias, lag
    and delay errors correlate positively: sigma^2 = 2 max(0, -c1 - c0/4) is sigma^2 for noise alone
    and 0 where the disturbance dominates (its sample c1 is ~c0/sqrt(n))."""
    m = MEM
    on = sp.Eq(started, 1)
    innov = _syms("e1n_ e2n_")
    c0, c1, sig_hat = _syms("nc0_ nc1_ sighat_")
    lam = 1 - sp.Rational(1, N_NOISE)
    steps: Steps = [(innov[i], _pw((X[i] - m[f"x{i + 1}_prev"] - (gain[i] * applied[i] + bias[i]) * h_prev, on),
                                   (0, True))) for i in range(2)]
    # the weighted mean square innovation of the run, for the standard error of the bias
    see, n_samp = _syms("see1n_ see2n_"), sp.Symbol("nsamp_", real=True)
    steps += [(see[i], _pw((m[f"see{i + 1}"] + weights[i] * innov[i] ** 2, on), (0, True))) for i in range(2)]
    steps.append((n_samp, _pw((m["n_samp"] + 1, on), (0, True))))
    steps += [(c0, _pw((lam * m["noise_c0"] + (1 - lam) * (innov[0] ** 2 + innov[1] ** 2) / 2, on), (0, True))),
              (c1, _pw((lam * m["noise_c1"] + (1 - lam) * (innov[0] * m["e1_prev"] + innov[1] * m["e2_prev"]) / 2,
                        on), (0, True))),
              (sig_hat, sp.sqrt(2 * sp.Max(0, -c1 - c0 / 4)))]
    return steps, innov, (c0, c1), sig_hat, {"see1": see[0], "see2": see[1], "n_samp": n_samp}


def _clock() -> tuple[Steps, Clock]:
    started, h_prev, th = _syms("started_b_ hprev_ th_")
    ya, xp, applied = _syms("ya1:6"), _syms("xp1:6"), _syms("ap1:3")
    m = MEM
    steps: Steps = [
        (started, _pw((1, _is(m["started"])), (0, True))),
        # the time stamps measure the hold of the last sample; a non-increasing one counts as dt
        (h_prev, _pw((t_in - m["t_prev"], sp.Eq(started, 1) & (t_in > m["t_prev"])), (dt, True))),
    ]
    # the input held over the last sample: the one sent `delay` samples before it
    steps += [(applied[i], _pw((m[f"q3_u{i + 1}"], delay > sp.Rational(3, 2)), (m[f"q2_u{i + 1}"], delay > HALF),
                               (m[f"q1_u{i + 1}"], True))) for i in range(2)]
    act_steps, weights, sums = _actuator_sums(started, h_prev, applied)
    # the actuator as measured at the last phase end (memory holds g - 1 and b: zeros are the prior)
    gain = (1 + m["dg1"], 1 + m["dg2"])
    bias = (m["b1"], m["b2"])
    noise_steps, innov, noise, sig_hat, noise_sums = _noise(started, h_prev, applied, gain, bias, weights)
    sums = {**sums, **noise_sums}
    steps += act_steps + noise_steps
    # delay samples: the inputs sent at the last `delay` samples are applied before the new one,
    # for dt each (the later hold times are not known yet), the oldest first, by the measured actuator
    older = hold_flow(X, [gain[i] * m[f"q2_u{i + 1}"] + bias[i] for i in range(2)], dt)
    steps += [(ya[i], _pw((older[i], delay > sp.Rational(3, 2)), (X[i], True))) for i in range(5)]
    newer = hold_flow(ya, [gain[i] * m[f"q1_u{i + 1}"] + bias[i] for i in range(2)], dt)
    steps += [(xp[i], _pw((newer[i], delay > HALF), (ya[i], True))) for i in range(5)]
    # (34) at the first sample unless theta is given; 0 where x1 = x2 = 0
    steps.append((th, _pw((m["theta"], sp.Eq(started, 1)), (theta_in, _is(theta_fixed)),
                          (sp.atan2(xp[1], xp[0]), (xp[0] ** 2 + xp[1] ** 2) > 0), (0, True))))
    return steps, Clock(started, h_prev, xp, th, gain, bias, sums, innov, noise, sig_hat)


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


def far_end_radius(fig: Figure8, c: "Coords", b, k4) -> sp.Expr:
    """r* of the z1 phase on side b of the far end of D1: z1 = 0 there, r*^3 = r^3 + z1_b / (b k4).

    z1_b = x4_bar - F(r, d, phi_b) is z1 on side b (phi_b = phi continued to that side of the branch
    cut): it does not move with mu2, so neither does r* when psi is held onto the set (at the far
    end itself it is r*^3 = b x4_bar / k4, as x4_bar - F = x4_bar - b k4 r^3 there).
    """
    phi_far = fig.gamma_c + b * sp.pi
    phi_b = phi_far + _wrap(c.phi - phi_far)
    z1_b = c.xb[3] - fig.F[1].subs({r: c.r, d: c.d, phi: phi_b}, simultaneous=True)
    return sp.cbrt(sp.Max(c.r**3 + z1_b / (b * k4), 0))


def _far_end_steps(fig: Figure8, c: "Coords", b, k4, when) -> tuple[Steps, sp.Symbol]:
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
    tau, psi_u, psi_err, over, out_c, cyc_end, cyc, kk, rmax, done, xinf, stop = _syms(
        "tauc_ psiu_ psierr_ over_ outc_ cycend_ cyclen_ kk_ rmaxn_ done_b_ xinf_ stop_")
    mode_m, sign_m, target_m, k_m = m["mode"], m["sign"], m["target"], m["k"]
    # the far end's r* (target holds the branch b) and psi continued across the cut, each computed only
    # in the mode that needs it (a step of its own, so that no CSE hoists its trig out of the branch)
    far_steps, rstar = _far_end_steps(fig, c, target_m, k4, sp.Eq(mode_m, MODE["Z1_AT_FAR_END"]))
    started = sp.Eq(clk.started, 1)
    # the floor of x1, x2 (see _tolerances): Case 1 follows Case 2 only beyond it
    p_floor = sp.Max(TOL_FLOOR * tol, N_SIG * clk.sigma, u_min * dt)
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
        (psi_err, _pw((_wrap(ph - gc - m["psi_set"]), _in_modes(mode_m, "Z1_AT_FAR_END", "Z2_AT_D2", "ENLARGE_R")),
                      (0, True))),
        (out_c, _pw((1, started & _ball(xb, m["size_cycle"], K_BALL)), (0, True))),
        # a watchdog: after 3 samples the measured progress must be >= WATCHDOG x the commanded one
        (stop, _pw((1, (m["n_phase"] >= 3) & (sp.Abs(m["tau0"]) - sp.Abs(tau) < WATCHDOG * m["cmd"] - m["arrive"]
                                                 - N_SIG * m["noise_tau"])),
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
        # (and no finer than one sample of the smallest input the actuator expresses)
        (floor, sp.Max(TOL_FLOOR * tol, noise, u_min * dt)),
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


def _decide(c: Coords, p: Progress, clk: Clock, lo: dict, tols, hyst, fig: Figure8, k4, g2_d2) -> tuple[Steps, Decision]:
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
    rz = far_end_radius(fig, c, new_target, k4)
    g2 = g2_d2.subs(r, r_x)
    pending, finish = _syms("npend_ nfin_")
    steps: Steps = [
        # a cycle that did not contract (its start above CONTRACT x the previous start) is counted;
        # (a cycle of Case 2 / Case 1 alone, that only removes x1 / x2, is not judged)
        (stall, _pw((m["stall"] + 1, started & _is(p.cycle_end) & _is(m["looped"]) & (size > CONTRACT * m["size_cycle"])),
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
        (new_sign, _by_mode(new_mode, {"D_TO_ZERO": _sgn(xb[1]), "R_TO_ZERO": _sgn(xb[0]), "Z1_AT_FAR_END": law_mu1,
                                       "Z2_AT_D2": law_mu1, "TRAVEL": law_mu2, "ENLARGE_R": law_mu1}, 1)),
        (new_target, _by_mode(new_mode, {"Z1_AT_FAR_END": c.sym["branch_"], "TRAVEL": _next_set(psi0, new_sign, tols.phi),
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
            "D_TO_ZERO": floor, "R_TO_ZERO": floor,
            "Z1_AT_FAR_END": e_z / (6 * k4 * sp.Max(rz, r_x) ** 2 + e_z / sp.Max(sp.Abs(tau0), floor)),
            "Z2_AT_D2": e_z / (2 * sp.Abs(g2) + e_z / sp.Max(sp.Abs(tau0), floor)),
            "TRAVEL": sp.Max(EPS_ARRIVE, tols.phi / 8) / p.kk}, ARR_REL * sp.Abs(tau0) + floor),
            ARR_SIG * noise_tau)),
    ]
    return steps, Decision(new_mode, new_sign, new_target, tau0, arrive, psi0, size, stall, status, steer1,
                           steer2, z1_ok, z2_ok, pending, noise_tau)


# --- stage 5: the input of the active phase ---------------------------------------------------

def _act(c: Coords, p: Progress, clk: Clock, dc: Decision, fig: Figure8, dyn: MuDynamics, lo: dict,
         tols, est: dict) -> tuple[Steps, list[sp.Expr]]:
    m = MEM
    xb, r_x, ph = c.xb, c.r, c.phi
    gc = fig.gamma_c
    cg = sp.cos(gc)
    th = clk.theta
    size = tols.size
    (mode_a, sign_a, target_a, tau_a, speed_a, k_a, arrive_a, pset_a, term, ub1u, ub2u, umag, sig0,
     sraw, land, sig1, smin, sig, perr, mu2h, dpsi, phim, ub1, ub2, u1r, u2r, clamp, u1o, u2o, mode_o,
     status_o, dband) = _syms(
        "modea_ signa_ targeta_ taua_ speeda_ ka_ arrivea_ pseta_ term_ ub1u_ ub2u_ umag_ sig0_ "
        "sraw_ land_ sig1_ smin_ sig_ perr_ mu2h_ dpsi_ phim_ ubf1_ ubf2_ u1r_ u2r_ clamp_ u1o_ u2o_ modeo_ "
        "statuso_ dband_")
    over = _is(p.over)

    def active(new, old):
        return _pw((new, over), (old, True))

    # the actuator as measured: re-estimated where a phase ends, kept in between
    ga, ba = _syms("ga1_ ga2_"), _syms("ba1_ ba2_")

    steps: Steps = [
        *[(ga[i], active(1 + est[f"dg{i + 1}"], 1 + m[f"dg{i + 1}"])) for i in range(2)],
        *[(ba[i], active(est[f"b{i + 1}"], m[f"b{i + 1}"])) for i in range(2)],
        (mode_a, active(dc.mode, m["mode"])),
        (sign_a, active(dc.sign, m["sign"])),
        (target_a, active(dc.target, m["target"])),
        (tau_a, active(dc.tau0, p.tau)),
        (k_a, active(p.kk, m["k"])),
        (arrive_a, active(dc.arrive, m["arrive"])),
        # at least two samples per phase: no mode change in two successive samples
        (speed_a, active(sp.Min(1, sp.Abs(dc.tau0) / (2 * dt)), m["speed"])),
        # mu1 phases hold psi on their set (a multiple of pi/2)
        (pset_a, active(sp.pi / 2 * sp.floor(dc.psi0 / (sp.pi / 2) + HALF), m["psi_set"])),
        (status_o, _pw((m["status"], _is(m["status"])), (STATUS["REACHED"], _is(p.done)),
                       (dc.status, over), (0, True))),
        (term, _pw((1, status_o > HALF), (0, True))),
    ]
    u_mu = dyn.u_of_mu
    at = {r: r_x, d: c.d}
    u_const = u_mu.subs({**at, phi: ph, mu1: sign_a, mu2: 0})
    u_trav = u_mu.subs({**at, phi: ph, mu1: 0, mu2: sign_a * k_a})
    mu1_modes = ("Z1_AT_FAR_END", "Z2_AT_D2", "ENLARGE_R")
    steps += [
        (ub1u, _by_mode(mode_a, {"D_TO_ZERO": 0, "R_TO_ZERO": -sign_a, "TRAVEL": u_trav[0], "EXIT_D": cg}, u_const[0])),
        (ub2u, _by_mode(mode_a, {"D_TO_ZERO": -sign_a, "R_TO_ZERO": 0, "TRAVEL": u_trav[1], "EXIT_D": 0}, u_const[1])),
        # |u_i| of (1), i.e. after the rotation (39)
        # and divided by the measured gains: what is sent
        (umag, sp.Max(sp.Abs(sp.cos(th) * ub1u - sp.sin(th) * ub2u) / ga[0],
                      sp.Abs(sp.sin(th) * ub1u + sp.cos(th) * ub2u) / ga[1])),
        # |u_i| <= u_max (0: no limit) by slowing the phase down ((1) is driftless), per sample
        (sig0, _pw((sp.Min(speed_a, u_max / umag), (u_max > 0) & (umag > 0)), (speed_a, True))),
        # land on the set: the measured remaining time over dt (signed: past the set, reverse); the
        # measured actuator gains make a unit of sig one unit of remaining time
        (sraw, tau_a / dt),
        (land, _pw((1, sp.Abs(sraw) <= sig0 * (1 + sp.Rational(1, 10**9))), (0, True))),
        (sig1, _clip(sraw, -sig0, sig0)),
        # never below what the actuator expresses: |u_i| >= u_min (a quantum; 0: no minimum)
        (smin, _pw((sp.Min(sig0, u_min / umag), (u_min > 0) & (umag > 0)), (0, True))),
        (sig, _pw((_sgn(sig1) * smin, sp.Abs(sig1) < smin), (sig1, True))),
        (dpsi, _pw((sign_a * k_a * sig * dt, sp.Eq(mode_a, MODE["TRAVEL"])), (0, True))),
        (perr, _pw((_wrap(ph - gc - pset_a), _in_modes(mode_a, *mu1_modes)), (0, True))),
        (dband, sp.Max(EPS_SNAP / 2, N_SIG * clk.sigma / sp.Max(r_x, tol))),
        (mu2h, -_clip(K_HOLD * (perr - _clip(perr, -dband, dband)) / dt, -HOLD_MAX, HOLD_MAX)),
        (phim, ph + _pw((dpsi, sp.Eq(mode_a, MODE["TRAVEL"])), (mu2h * dt, True)) / 2),  # (27) at the mid-sample phi
    ]
    u_trav_mid = u_mu.subs({**at, phi: phim, mu1: 0, mu2: sign_a * k_a * sig})
    u_mu1_mid = u_mu.subs({**at, phi: phim, mu1: sign_a * sig, mu2: mu2h})
    steps += [
        (ub1, _by_mode(mode_a, {"TRAVEL": u_trav_mid[0], **{n: u_mu1_mid[0] for n in mu1_modes}}, sig * ub1u)),
        (ub2, _by_mode(mode_a, {"TRAVEL": u_trav_mid[1], **{n: u_mu1_mid[1] for n in mu1_modes}}, sig * ub2u)),
        (u1r, sp.cos(th) * ub1 - sp.sin(th) * ub2),  # (39): what the plant should receive over the sample
        (u2r, sp.sin(th) * ub1 + sp.cos(th) * ub2),
    ]
    # through the actuator: a known first-order lag T is inverted over the sample (the command whose
    # lagged response, from the actuator's present output ua, integrates to u dt), then the measured
    # gain and bias (u sent = (command - b) / g); the sent u is clamped to u_max
    lr, e_lag = _syms("lagr_ lage_")
    cmd, sent, c_out = _syms("cmd1_ cmd2_"), _syms("snt1_ snt2_"), _syms("cout1_ cout2_")
    steps += [(lr, _pw(((lag / dt) * (1 - sp.exp(-dt / lag)), lag > 0), (0, True))),
              (e_lag, _pw((sp.exp(-dt / lag), lag > 0), (0, True)))]
    for i, ur in enumerate((u1r, u2r)):
        steps += [(cmd[i], (ur - lr * m[f"ua{i + 1}"]) / (1 - lr)),
                  (sent[i], (cmd[i] - ba[i]) / ga[i])]
    steps += [
        # the travel's u at the mid-sample phi can exceed its estimate at phi: clamp what is sent
        (clamp, _pw((sp.Min(1, u_max / sp.Max(sp.Abs(sent[0]), sp.Abs(sent[1]))),
                     (u_max > 0) & (sp.Max(sp.Abs(sent[0]), sp.Abs(sent[1])) > u_max)), (1, True))),
        (u1o, _pw((0, _is(term)), (clamp * sent[0], True))),
        (u2o, _pw((0, _is(term)), (clamp * sent[1], True))),
    ]
    steps += [(c_out[i], ga[i] * uo + ba[i]) for i, uo in enumerate((u1o, u2o))]
    steps.append((mode_o, _pw((0, _is(term)), (mode_a, True))))
    z1_ok, z2_ok = dc.z1_ok, dc.z2_ok
    new_mode = dc.mode
    plan = {}
    plan["plan_end"] = _pw((m["plan_end"], ~over), (-1, _is(dc.steer1)),
                           (0, sp.Ne(p.cycle, m["cycle"]) | z1_ok | _in_modes(new_mode, "Z1_AT_FAR_END", "ENLARGE_R")),
                           (c.sym["choice_"] + 1, True))
    plan["plan_d2"] = _pw((m["plan_d2"], ~over), (-1, _is(dc.steer2)),
                          (0, sp.Ne(p.cycle, m["cycle"]) | ~z1_ok | z2_ok | _in_modes(new_mode, "Z2_AT_D2", "ENLARGE_R")),
                          (c.sym["grow2_"] + 1, True))
    new = {
        "started": sp.Integer(1),
        "theta": th,
        "mode": mode_o,
        "status": status_o,
        "cycle": p.cycle,
        "target": target_a,
        "speed": speed_a,
        "sign": sign_a,
        "psi_prev": active(dc.psi0, p.psi_u) + dpsi,
        "n_changes": m["n_changes"] + _pw((1, sp.Ne(mode_o, m["mode"]) & sp.Eq(clk.started, 1)), (0, True)),
        "size_cycle": _pw((size, sp.Eq(clk.started, 0) | _is(p.cycle_end)), (m["size_cycle"], True)),
        "k": k_a,
        "r_max": p.rmax,
        **plan,
        "cmd": active(0, m["cmd"]) + sp.Abs(sig) * dt,
        "tau0": active(dc.tau0, m["tau0"]),
        "n_phase": active(0, m["n_phase"]) + 1,
        "n_land": active(0, m["n_land"]) + land,
        "arrive": arrive_a,
        "psi_set": pset_a,
        "size0": _pw((size, sp.Eq(clk.started, 0)), (m["size0"], True)),
        "stall": active(dc.stall, m["stall"]),
        "n_phases": m["n_phases"] + _pw((1, over), (0, True)),
        # the cycle has run a loop (any phase but Case 2 and Case 1)
        "looped": _pw((0, _is(p.cycle_end) | sp.Eq(clk.started, 0)), (1, ~_in_modes(mode_a, "D_TO_ZERO", "R_TO_ZERO")),
                      (m["looped"], True)),
        "pending": active(dc.pending, m["pending"]),
        "noise_tau": active(dc.noise_tau, m["noise_tau"]),
        "n_finish": m["n_finish"] + _pw((1, over & _is(dc.pending)), (0, True)),
        "n_stop": _pw((0, over & ~_is(p.stop)), (m["n_stop"] + 1, over), (m["n_stop"], True)),
        # the queue holds the constant input (in sent units) with the integral the actuator delivers
        **{f"q1_u{i + 1}": ((1 - lr) * c_out[i] + lr * m[f"ua{i + 1}"] - ba[i]) / ga[i] for i in range(2)},
        **{f"dg{i + 1}": ga[i] - 1 for i in range(2)}, **{f"b{i + 1}": ba[i] for i in range(2)},
        "q2_u1": m["q1_u1"], "q2_u2": m["q1_u2"],
        **{f"ua{i + 1}": c_out[i] + (m[f"ua{i + 1}"] - c_out[i]) * e_lag for i in range(2)},
        "q3_u1": m["q2_u1"], "q3_u2": m["q2_u2"],
        "t_prev": t_in, "x1_prev": X[0], "x2_prev": X[1],
        **clk.sums,
        "e1_prev": clk.innov[0], "e2_prev": clk.innov[1], "noise_c0": clk.noise[0], "noise_c1": clk.noise[1],
    }
    # a run that has ended keeps its memory (its status says why), sends u = 0 and forgets nothing
    outputs = [u1o, u2o] + [new[n] for n in MEMORY]
    return steps, outputs


def _shared_trig(steps: Steps, outputs: list, angles) -> tuple[Steps, list]:
    """cos and sin of each angle computed once, right after it, and used by every later step (each
    step's own CSE would compute them again: ~15 calls a sample of the scalar kernel)."""
    for a in angles:
        k = next(i for i, (s, _) in enumerate(steps) if s == a)
        c, sn = sp.Symbol(f"cos_{a}", real=True), sp.Symbol(f"sin_{a}", real=True)
        sub = {sp.cos(a): c, sp.sin(a): sn}
        steps = [*steps[: k + 1], (c, sp.cos(a)), (sn, sp.sin(a)),
                 *[(s, e.subs(sub)) for s, e in steps[k + 1:]]]
        outputs = [e.subs(sub) for e in outputs]
    return steps, outputs


def digital_program(fig: Figure8, inv: Inverse, dyn: MuDynamics) -> tuple[Steps, list[sp.Expr]]:
    """Assignments and outputs (DIGITAL_OUTPUTS) of one controller step, for fig's gamma."""
    law_steps, law_out = law_program(fig, inv, dyn)
    sym = {str(s): s for s, _ in law_steps}
    clk_steps, clk = _clock()
    # the law at the state the new input starts from, in the pre-rotation of the first sample
    sub = {**dict(zip(X, clk.xp, strict=True)), theta: clk.theta}
    law_steps = [(s, e.subs(sub, simultaneous=True)) for s, e in law_steps]
    law_out = [e.subs(sub, simultaneous=True) for e in law_out]
    i_psi = [str(s) for s, _ in law_steps].index("psi_")  # xb, r, d, phi, z come before psi_
    coords = Coords(tuple(sym[f"xb{k}"] for k in range(1, 6)), sym["r_"], sym["d_"], sym["phi_"], sym["z2_"], sym)
    k4 = sp.Rational(3, 2) * sp.pi * alpha  # |x4 - z1| / r^3 at the far end (derived, see law.py)
    g2_d2 = sp.diff(dyn.xi_dot[4], mu1).subs(phi, fig.gamma_c + sp.pi / 2)  # z2_dot/mu1 at D2
    prog_steps, prog = _progress(clk, coords, fig, k4, g2_d2)
    tol_steps, tols = _tolerances(coords, prog, clk)
    hyst_steps, hyst = _law_with_hysteresis(law_steps[i_psi:], coords, prog, clk, tols)
    lo = dict(zip(LAW_OUTPUTS, [e.subs({eps_phi: tols.phi, eps_r: tols.r, eps_z: tols.z}) for e in law_out],
                  strict=True))
    dec_steps, dec = _decide(coords, prog, clk, lo, tols, hyst, fig, k4, g2_d2)
    est_steps, est = _actuator_estimate(clk.sums)
    act_steps, outputs = _act(coords, prog, clk, dec, fig, dyn, lo, tols, est)
    lazy = tol_steps + hyst_steps + dec_steps + est_steps  # evaluated only where a phase is over
    steps = clk_steps + law_steps[:i_psi] + prog_steps + lazy + act_steps
    steps, outputs = _shared_trig(steps, outputs, (clk.theta, coords.phi))
    names = [str(s) for s, _ in steps]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:  # one name, two values: the printers would overwrite one with the other
        raise ValueError(f"digital_program: steps assigned twice: {', '.join(clash)}")
    LAZY[fig.gamma_key] = (prog.over, {s for s, _ in lazy})
    return steps, outputs


# --- the generated function's arguments ------------------------------------------------------

def digital_specs(figs, invs, dyns) -> list:
    """The controller step for both gamma: crosschain_digital_step_g0 / _gpi."""
    args = [Arg("x", X, "measured state (x1, ..., x5) of (1)"),
            Arg("m", M, f"controller memory ({', '.join(MEMORY)}); all zeros = not started"),
            Arg("t", (t_in,), "time stamp of the measurement (s); without one, t_prev + dt", vector=False),
            Arg("alpha", (alpha,), "aspect ratio alpha > 0 of the loop (14)", vector=False),
            Arg("dt", (dt,), "sampling period > 0 (u is held for dt)", vector=False),
            Arg("tol", (tol,), "done once max|x_i| <= tol; u = 0 from then on", vector=False),
            Arg("u_max", (u_max,), "|u_i| <= u_max by slowing down; 0: no limit", vector=False),
            Arg("u_min", (u_min,), "the smallest |u_i| the actuator expresses (a quantum); 0: none", vector=False),
            Arg("theta", (theta_in,), "pre-rotation angle, used when theta_fixed = 1", vector=False),
            Arg("theta_fixed", (theta_fixed,), "1: use theta; 0: (34) from the first sample", vector=False),
            Arg("direction", (direction,), "plan input of the law (see crosschain_law_*)", vector=False),
            Arg("d2_point", (d2_point,), "plan input of the law (see crosschain_law_*)", vector=False),
            Arg("delay", (delay,), "samples between the measurement and the start of its input (0, 1, 2)",
                vector=False),
            Arg("lag", (lag,), "time constant of a first-order actuator lag (s) to invert; 0: none", vector=False)]
    out = []
    for g, k in (("0", "g0"), ("pi", "gpi")):
        steps, outputs = digital_program(figs[g], invs[g], dyns[g])
        out.append(Spec(f"crosschain_digital_step_{k}", args, outputs, (len(outputs),),
                        f"One sample of the digital controller (Section III-D as a sampled-data hybrid "
                        f"controller with memory), gamma = {g}.", "(" + ", ".join(DIGITAL_OUTPUTS) + ")",
                        singular=True, steps=steps, lazy=LazySteps(LAZY[g][0], frozenset(LAZY[g][1]))))
    return out
