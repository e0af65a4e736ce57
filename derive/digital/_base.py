"""The digital step's vocabulary: its memory, status, design constants and the SymPy helpers the stages share."""

from __future__ import annotations

import sympy as sp

from derive.law import Mode, d2_point, direction, eps_z
from derive.model import X, alpha, f, u1, u2

MEMORY = ("started", "theta", "mode", "status", "cycle", "target", "speed", "sign", "psi_prev", "n_changes",
          "size_cycle", "k", "r_max", "plan_end", "plan_d2", "cmd", "tau0",
          "n_phase", "n_land", "arrive", "psi_set", "size0", "stall", "n_phases", "q1_u1", "q1_u2", "q2_u1",
          "q2_u2", "q3_u1", "q3_u2", "t_prev", "x1_prev", "x2_prev", "saa1", "sa1", "s111", "sxa1", "sx1",
          "saa2", "sa2", "s112", "sxa2", "sx2", "sxx1", "sxx2", "n_samp", "ua1", "ua2", "dg1", "b1", "dg2", "b2",
          "looped", "pending", "n_finish", "noise_tau",
          "e1_prev", "e2_prev", "noise_c0", "noise_c1", "n_stop", "carry1", "carry2")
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
    "LIMITS": ((("dt_max", DT_MAX), ("max_delay", MAX_DELAY)),
               "the largest sample time (s) and delay (samples) served"),
}

t_in, dt, tol, u_max, u_min, theta_in, theta_fixed, delay, lag, unit_input = sp.symbols(
    "t dt tol u_max u_min theta_in theta_fixed delay lag unit_input", real=True)
PARAMS = (alpha, dt, tol, u_max, u_min, theta_in, theta_fixed, direction, d2_point, delay, lag, unit_input)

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
# r*^3 = r^3 + z1_b / (b k4) cancels two size^3 terms at the far end: r* carries up to cbrt(2^-45) r = 2^-15 r
# of rounding (128 ulp of r^3; 1,000 s of a z1 phase from (1000, 0, 0, 0, 0) measure ~1 ulp), which the
# watchdog allows in tau0 and tau
R_STAR_ROUND = sp.Rational(1, 2**15)
DRIFT_MAX = sp.Rational(1, 20)  # a mu1 phase whose psi left its set by 0.05 rad ends
K_HOLD = sp.Rational(1, 2)  # mu1 phases hold psi on their set: mu2 = -K_HOLD (psi - set)/dt
HOLD_MAX = 1  # at most 1 rad/s
# the state never leaves K_BALL x the homogeneous size of the cycle start / first sample (the law's own
# excursion reaches 8.6 x on [-2, 2]^5)
K_BALL = 16
CONTRACT = sp.Rational(9, 10)  # a cycle that starts above 0.9 x the previous start did not contract
N_STALL = 3  # three such cycles in a row: STALLED
N_FINISH = 4  # phases allowed to close the loop before a run ends without tol
N_STOP = 6  # a cycle whose phases are stopped by the watchdog 6 times in a row ends (and did not contract)
CYCLES_MAX = 60  # EXHAUSTED after this many cycles
PHASES_MAX = 1500  # or this many phases
W_PRIOR = sp.Rational(1, 10)  # the gain estimate's prior: gain 1, worth one sample at |u_i| = 0.1
PRIOR_WEIGHT = sp.Rational(1, 10**6)  # the prior (g, b) = (1, 0) is worth 1e-6 of a sample (solvable, no pull)
SUM_ROUNDING = sp.Rational(1, 10**12)  # relative rounding of a run's sums of squares (1e4 samples x 1e-16)
N_FIT = 6  # samples before a gain or bias is judged: 4 residual degrees of freedom at least
GAIN_MIN, GAIN_MAX = sp.Rational(1, 2), 2
BIAS_MAX = sp.Rational(1, 10)  # |b| <= 0.1 (a larger bias is no actuator the law can steer with)
BIAS_SIGNIFICANT = 4  # a measured gain or bias is used once 4 standard errors from the prior (6e-5 false alarms)
N_NOISE = 200  # samples: the measurement-noise estimate forgets with this time constant
ARR_SIG = 2  # a phase arrives within 2 sigma of its remaining time's noise
N_SIG = 6  # no decision finer than N_SIG x the measured noise (the max of 5 Gaussians over 1e4 samples ~ 4.7)
PHI_TOL_MAX = sp.pi / 8  # the law's psi tolerance, widened by the noise on small loops, at most pi/8
# a phase lasts at least N_LAG time constants of a told actuator lag: the inversion makes each sample's
# mean input the law's, but the path within a sample still bends with the lag's transient from the
# previous input, an error of order lag / (phase length) relative to the phase; at 2 samples a phase and
# lag = dt/5 (dt = 5e-2) it exceeds what a residual cycle removes, and the cycles stop contracting at 3e-6
N_LAG = 20
# the unit-input law (u = K/||K||, samples on the unit clock): a held travel advances at most H_UNIT rad a
# sample, the angle a held travel follows at DT_MAX (its rate at ||u|| = 1 grows as 1/r); measured on 20
# bench states at dt = 1e-2, median T / T_opt 1.87, 1.79, 1.81 at 0.1, 0.2, 0.3 rad (a larger angle leaves
# a larger residual, a smaller one travels slower)
H_UNIT = sp.Rational(1, 5)
# the unit-input law's travels after the cycle's z1 phase hold z1 (until the z2 phase), then z2, on 0 with
# mu1 (as mu1 phases hold psi with mu2): a held travel drifts z by O(h^2 r^3) a quarter loop, which nothing
# later in the cycle removes (at dt = 1e-2 ~2e-4 r^3 after the first cycle, which then took two more);
# K_Z of the measured z a sample, |mu1| at most MUZ_MAX x the travel's r |mu2| (z1_dot/mu1 vanishes at
# D2, z2_dot/mu1 at D)
K_Z = sp.Rational(1, 2)
MUZ_MAX = sp.Rational(1, 2)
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


def x_floor(sigma, fine=None) -> sp.Expr:
    """No x_i (or remaining time of Case 1 / Case 2) finer than this: `fine` (tol / 8 by default),
    N_SIG x the measured noise sigma, or one sample of the smallest input the actuator expresses."""
    return sp.Max(TOL_FLOOR * tol if fine is None else fine, N_SIG * sigma, u_min * dt)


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
