"""Baseline: the hybrid simulator before the closed-form phases (kept in bench/ only).

Each phase's duration comes from the law's outputs by hand-written formulas, constant-input
phases use the affine flow of (1), and travel phases are integrated in x by the Chebyshev
spectral method (crosschain._model.flow.integrate_inputs). The bench measures
crosschain._sim.hybrid against it in the same run, and tests/test_closed.py uses it as the
reference event sequence (its durations and its integrator are independent of
derive/phases.py).
"""

from __future__ import annotations

import math

import numpy as np

from bench._spectral import integrate_inputs
from crosschain import Mode, flow_constant_input
from crosschain._model.dynamics import mu_to_u, xi_dot
from crosschain._model.transform import rotate, to_x

HALF_PI = 0.5 * math.pi


def _next_set(psi: float, direction: float, eps: float) -> float:
    """The next multiple of pi/2 strictly ahead of psi in the direction of travel."""
    k = psi / HALF_PI
    if direction > 0:
        return (math.floor(k + 2 * eps / HALF_PI) + 1) * HALF_PI
    return (math.ceil(k - 2 * eps / HALF_PI) - 1) * HALF_PI


def _phase(K, x: np.ndarray):
    """(mode, mu, u or u(t), duration) of the phase the law starts at x."""
    out = K.law(x)
    mode = int(out.mode[0])
    mu, u = out.mu[0], out.u[0]
    r, d, psi = float(out.r[0]), float(out.d[0]), float(out.psi[0])
    phi = psi + K.gamma_c
    xi = np.array([r, d, phi, out.z1[0], out.z2[0]])
    if mode == Mode.ORIGIN:
        return mode, mu, u, 0.0
    if mode == Mode.D_TO_ZERO:
        return mode, mu, u, abs(rotate(x, K.theta)[1])
    if mode == Mode.R_TO_ZERO:
        return mode, mu, u, r / abs(math.cos(phi))
    if mode == Mode.Z1_AT_FAR_END:
        k = to_x([1.0, d, phi, 0.0, 0.0], K.alpha, K.gamma)[3]
        r_star = (rotate(x, K.theta)[3] / k) ** (1.0 / 3.0)
        return mode, mu, u, abs(r - r_star) / abs(math.cos(phi))
    if mode == Mode.Z2_AT_D2:
        g2 = xi_dot(xi, [1.0, 0.0], K.alpha, K.gamma)[4]
        return mode, mu, u, abs(out.z2[0] / g2)
    if mode == Mode.TRAVEL:
        target = _next_set(psi, mu[1], K.eps[0])
        c, s = math.cos(K.theta), math.sin(K.theta)
        rot = np.array([[c, -s], [s, c]])

        def u_of_t(t, xi=xi, m2=mu[1]):
            xis = np.repeat(xi[None, :], len(t), axis=0)
            xis[:, 2] = phi + m2 * t
            return mu_to_u(xis, np.broadcast_to([0.0, m2], (len(t), 2)), K.alpha) @ rot.T

        return mode, mu, u_of_t, abs(target - psi)
    if mode == Mode.ENLARGE_R:
        return mode, mu, u, abs(out.r_target[0] - r) / abs(math.cos(phi))
    return mode, mu, u, float(out.r_target[0])


def spectral_hybrid(K, x0, dt: float = 1e-3, t_max: float = 100.0, dense: bool = True,
                    max_phases: int = 10_000) -> dict:
    """The old event-driven run: modes and start times of the phases, samples, outcome."""
    x, t = np.array(x0, dtype=float), 0.0
    short = 0
    modes, starts, ts_all, xs_all, us_all = [], [], [], [], []
    for _ in range(max_phases):
        mode, _mu, u, tau = _phase(K, x)
        short = short + 1 if tau <= 1e-13 * (1.0 + t) else 0
        if short > 3:
            break
        modes.append(mode)
        starts.append(t)
        if mode == Mode.ORIGIN:
            return {"modes": modes, "starts": starts, "reached": True, "t_final": t, "x_final": x,
                    "t": ts_all, "x": xs_all, "u": us_all}
        if not math.isfinite(tau) or tau < 0:
            raise RuntimeError(f"phase {mode} has no finite duration at t = {t}")
        tau = min(tau, t_max - t)
        n_out = int(min(max(math.ceil(tau / dt), 1), 4000)) if dense else 1
        ts = np.linspace(0.0, tau, n_out + 1)[:-1]
        if callable(u):
            arc = integrate_inputs(x, u, tau, n=48 if tau <= 2.0 else 96)
            xs, us, x_end = arc(ts), u(ts), arc.x[-1]
        else:
            xs, us = flow_constant_input(x, u, ts), np.broadcast_to(u, (ts.size, 2))
            x_end = flow_constant_input(x, u, tau)
        ts_all.append(t + ts)
        xs_all.append(xs)
        us_all.append(us)
        x, t = x_end, t + tau
        if t >= t_max:
            break
    return {"modes": modes, "starts": starts, "reached": False, "t_final": math.nan, "x_final": x,
            "t": ts_all, "x": xs_all, "u": us_all}


def mode_changes(modes: list[int], starts: list[float]) -> list[tuple[float, int, int]]:
    """(time, old, new) of every mode change."""
    return [(starts[i], modes[i - 1], modes[i]) for i in range(1, len(modes)) if modes[i] != modes[i - 1]]
