"""A machine's sample loop around a digital controller: the imperfections of issue 17, seeded.

One sample k at time t_k: the controller measures y_k = x(t_k) + noise (optionally told t_k),
returns u_k; the actuator applies, over [t_k, t_{k+1}), the command of `delay` samples ago,
quantized, times per-input gains, plus a bias, limited to |u_i| <= limit, through a first-order
lag; the plant (1) is integrated over the true hold time h_k = dt (1 + jitter U(-1, 1)) (or
2 dt on a missed sample), exactly for a held input (the flow of (1) under constant u is
x + h f(x, u)), by RK4 sub-steps under a lag, or by solve_ivp on request. Nothing here is told
to the controller unless the controller is built with it (delay=, time stamps).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

import crosschain
from crosschain._law.digital import MEMORY_FIELDS


@dataclass(frozen=True)
class Imperfection:
    """What the machine does differently from the ideal loop (all off by default)."""

    delay: int = 0  # samples between the measurement and the application of its u
    jitter: float = 0.0  # relative: h = dt (1 + jitter U(-1, 1))
    missed: float = 0.0  # probability that a sample is missed (the input is held for one more dt)
    gains: tuple[float, float] = (1.0, 1.0)  # applied u_i = g_i u_i + b_i
    bias: tuple[float, float] = (0.0, 0.0)
    quantum: float = 0.0  # commands are rounded to multiples of this
    lag: float = 0.0  # time constant of a first-order actuator lag (0: none)
    noise: float = 0.0  # standard deviation of the measurement noise on each x_i
    limit: float = 0.0  # the actuator saturates at |u_i| <= limit (0: none)
    continuous: bool = False  # integrate the plant by solve_ivp instead of the exact hold flow
    tell_delay: bool = False  # build the controller with delay=self.delay
    tell_time: bool = False  # call ctrl(y, t=t_k)
    tell_lag: bool = False  # build the controller with lag=self.lag

    def label(self) -> str:
        parts = []
        for name, default in asdict(Imperfection()).items():
            value = getattr(self, name)
            if value != default and not name.startswith("tell_"):
                parts.append(f"{name}={value}")
        told = [n[5:] for n in ("tell_delay", "tell_time", "tell_lag") if getattr(self, n)]
        return ", ".join(parts) + (f" (told: {', '.join(told)})" if told else "") if parts or told else "none"


def f_plant(x, u):
    """(1), plain floats: x' = h1(x) u1 + h2(x) u2."""
    x1, x2, x3 = x[0], x[1], x[2]
    a, b = u
    return (a, b, b * x1 - a * x2, b * x1 * x1 - a * (x3 + x1 * x2), b * (x1 * x2 - x3) - a * x2 * x2)


def hold_flow(x, u, h):
    """Exact flow of (1) for a held u over h (the flow is affine in t)."""
    dx = f_plant(x, u)
    return [x[i] + h * dx[i] for i in range(5)]


def hom_size(x) -> float:
    """max(|x1|, |x2|, |x3|^(1/2), |x4|^(1/3), |x5|^(1/3)): the size the dilation of (1) keeps."""
    a = [abs(float(v)) for v in x]
    return max(a[0], a[1], a[2] ** 0.5, a[3] ** (1 / 3), a[4] ** (1 / 3))


def states(n_box: int = 11, seed: int = 1, box: float = 2.0) -> list[tuple[str, np.ndarray]]:
    """(51), n_box seeded states of [-box, box]^5 and two on the switching sets (sigma2 and D)."""
    from crosschain.montecarlo import special_states

    out = [("(51)", np.array(crosschain.PAPER_X0))]
    rng = np.random.default_rng(seed)
    out += [(f"box {seed}#{i}", x) for i, x in enumerate(rng.uniform(-box, box, (n_box, 5)))]
    special = dict(special_states())
    out += [("sigma2, d > 0", special["sigma2, d > 0"]), ("D, x2 = 0", special["D, x2 = 0 (stays in D)"])]
    return out


@dataclass
class Run:
    """One closed-loop run of a machine."""

    label: str
    x0: list
    dt: float
    reached: bool  # the plant state itself was within tol at the sample the controller stopped
    t_end: float  # time the controller said done (nan: still running at t_max)
    err: float  # max|x_i| at t_end (or at t_max)
    err_hom: float
    sup_inf: float  # sup over the run of max|x_i|
    sup_hom: float  # sup over the run of |x|_hom, and its ratio to |x0|_hom
    sup_ratio: float
    min_hom: float  # smallest |x|_hom seen, and the largest growth after it (|x|_hom / min)
    regrowth: float
    cycles: int
    n_changes: int
    status: str
    samples: int
    trace: list = field(default_factory=list)
    # sup over the run of the homogeneous size of the pre-rotated state (36)-(38) over that of the first
    # sample: the norm of the controller's safety ball (derive/digital K_BALL), nan without memory
    sup_ball: float = math.nan


class Machine:
    """The actuator and plant between two samples (see the module docstring)."""

    def __init__(self, imp: Imperfection, dt: float, seed: int) -> None:
        self.imp, self.dt = imp, dt
        self.rng = np.random.default_rng(seed)
        self.queue = [(0.0, 0.0)] * imp.delay  # commands sent, not yet applied
        self.u_act = (0.0, 0.0)  # the actuator's output (lag state)

    def actuate(self, u) -> tuple[float, float]:
        imp = self.imp
        out = []
        for i in range(2):
            v = float(u[i])
            if imp.quantum > 0:
                v = imp.quantum * round(v / imp.quantum)
            v = imp.gains[i] * v + imp.bias[i]
            if imp.limit > 0:
                v = min(imp.limit, max(-imp.limit, v))
            out.append(v)
        return out[0], out[1]

    def hold_time(self) -> float:
        imp = self.imp
        h = self.dt * (1.0 + imp.jitter * self.rng.uniform(-1.0, 1.0)) if imp.jitter else self.dt
        if imp.missed and self.rng.uniform() < imp.missed:
            h += self.dt
        return h

    def advance(self, x, u_cmd, h):
        """x(t_k + h) from x(t_k) with the command u_cmd sent at t_k."""
        imp = self.imp
        if imp.delay:
            self.queue.append((float(u_cmd[0]), float(u_cmd[1])))
            u_cmd = self.queue.pop(0)
        target = self.actuate(u_cmd)
        if imp.lag > 0:
            return self._lagged(x, target, h)
        if imp.continuous:
            return self._ivp(x, lambda t: target, h)
        return hold_flow(x, target, h)

    def _lagged(self, x, target, h):
        T = self.imp.lag
        u0 = self.u_act

        def u_of(t):
            e = math.exp(-t / T)
            return (target[0] + (u0[0] - target[0]) * e, target[1] + (u0[1] - target[1]) * e)

        e = math.exp(-h / T)
        self.u_act = (target[0] + (u0[0] - target[0]) * e, target[1] + (u0[1] - target[1]) * e)
        if self.imp.continuous:
            return self._ivp(x, u_of, h)
        n = max(8, math.ceil(16 * h / T))  # RK4 sub-steps: error ~ (h/n/T)^4 of the lag transient
        s = h / n
        y = list(x)
        for j in range(n):
            t = j * s
            k1 = f_plant(y, u_of(t))
            k2 = f_plant([y[i] + 0.5 * s * k1[i] for i in range(5)], u_of(t + 0.5 * s))
            k3 = f_plant([y[i] + 0.5 * s * k2[i] for i in range(5)], u_of(t + 0.5 * s))
            k4 = f_plant([y[i] + s * k3[i] for i in range(5)], u_of(t + s))
            y = [y[i] + s / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(5)]
        return y

    @staticmethod
    def _ivp(x, u_of, h):
        from scipy.integrate import solve_ivp

        sol = solve_ivp(lambda t, y: f_plant(y, u_of(t)), (0.0, h), list(x), rtol=1e-10, atol=1e-13)
        return [float(v) for v in sol.y[:, -1]]


def run(x0, imp: Imperfection, *, dt: float = 1e-2, t_max: float = 60.0, seed: int = 0, label: str = "",
        make=None, tol: float = 1e-6, trace: bool = False, **ctrl_kw) -> Run:
    """Run one controller (make(dt, **kw), DigitalController by default) on the machine imp."""
    make = make or crosschain.DigitalController
    kw = dict(ctrl_kw)
    if imp.tell_delay:
        kw["delay"] = imp.delay
    if imp.tell_lag:
        kw["lag"] = imp.lag
    ctrl = make(dt, tol=tol, **kw)
    mach = Machine(imp, dt, seed)
    x = [float(v) for v in x0]
    h0 = hom_size(x)
    t, k = 0.0, 0
    sup_inf, sup_hom = max(abs(v) for v in x), h0
    min_hom, regrowth = h0, 1.0
    t_end, rows = math.nan, []
    ball, sup_ball = None, math.nan  # (theta, size0): the safety ball's rotation and size, from the first sample
    while t <= t_max:
        y = [x[i] + imp.noise * mach.rng.standard_normal() for i in range(5)] if imp.noise else x
        u = ctrl(y, t=t) if imp.tell_time else ctrl(y)
        if ball is None and hasattr(ctrl, "memory"):
            mem = dict(zip(MEMORY_FIELDS, np.asarray(ctrl.memory).tolist(), strict=True))
            ball = (mem["theta"], mem["size0"])
            sup_ball = _ball_ratio(x, ball)
        if trace:
            rows.append((t, *x, float(u[0]), float(u[1]), int(ctrl.mode), *np.asarray(ctrl.memory).tolist()))
        if ctrl.done:
            t_end = t
            for _ in range(imp.delay):  # the inputs in flight are still applied (u = 0 after them)
                x = mach.advance(x, (0.0, 0.0), mach.hold_time())
                sup_ball = max(sup_ball, _ball_ratio(x, ball)) if ball else sup_ball  # what the ball bound counts
            break
        h = mach.hold_time()
        x = mach.advance(x, u, h)
        t += h
        k += 1
        if not all(math.isfinite(v) for v in x):
            break
        hs = hom_size(x)
        sup_inf, sup_hom = max(sup_inf, max(abs(v) for v in x)), max(sup_hom, hs)
        sup_ball = max(sup_ball, _ball_ratio(x, ball)) if ball else sup_ball
        if hs < min_hom:
            min_hom = hs
        elif min_hom > 0:
            regrowth = max(regrowth, hs / min_hom)
    err = max(abs(v) for v in x)
    status = str(getattr(ctrl, "status", "done" if ctrl.done else "running"))
    reached = bool(getattr(ctrl, "reached", ctrl.done) and err <= tol)
    return Run(label, [float(v) for v in x0], dt, reached, t_end, err, hom_size(x), sup_inf, sup_hom,
               sup_hom / h0 if h0 > 0 else math.inf, min_hom, regrowth, int(ctrl.cycle),
               int(ctrl.n_mode_changes), status, k, rows, sup_ball)


def _ball_ratio(x, ball) -> float:
    """|x_bar|_hom / size0: x pre-rotated by the controller's theta (36)-(38), over its first sample's size."""
    theta, size0 = ball
    return hom_size(crosschain.rotate(np.asarray(x, dtype=float), theta)) / size0 if size0 > 0 else math.inf


__all__ = ["Imperfection", "Machine", "Run", "hold_flow", "hom_size", "run", "states"]
_ = replace
