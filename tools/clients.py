"""The digital controller in the loops its users write (docs/clients.md, tests/test_clients.py).

Each loop is written as a user would, from the paper alone: the plant is (1) with h1, h2 as
printed in Section II-A (not crosschain's generated field), u is held for one sample, and
the controller is called exactly once per sample. Sample maps: the exact zero-order hold
(the flow of (1) under constant u is affine in t), scipy's solve_ivp over the sample, a
CasADi integrator over the sample with u a parameter; and python-control (as_nlsys +
interconnect + input_output_response).

Usage: ``python tools/clients.py [--dt 1e-2] [--n 2] [--doc docs/clients.md]``: prints, per
client and state, the final ||x||_inf, the time the controller reported done, and the hybrid
(event-driven) reach time, as the Markdown table of docs/clients.md (written between its
markers with --doc).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import crosschain

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:  # run as a script: tools/ is not a package on the path
    sys.path.insert(0, str(ROOT))
from tools._pages import write_between  # noqa: E402

STATE_NAMES = [f"x[{i}]" for i in range(5)]


def paper_rhs(x, u) -> np.ndarray:
    """(1) with h1, h2 as printed in Section II-A."""
    x1, x2, x3 = x[0], x[1], x[2]
    return np.array([u[0], u[1], -x2 * u[0] + x1 * u[1], -(x3 + x1 * x2) * u[0] + x1 * x1 * u[1],
                     -x2 * x2 * u[0] + (x1 * x2 - x3) * u[1]])


def exact_zoh(dt: float):
    """x(t + dt) = x + dt f(x, u): exact, (1) under constant u is affine in t."""
    return lambda x, u: x + dt * paper_rhs(x, u)


def solve_ivp_map(dt: float):
    """One sample of (1) with u held, integrated by scipy's RK45."""
    from scipy.integrate import solve_ivp

    def step(x, u):
        # RK45 on a solution affine in t is exact up to rounding; rtol/atol only bound the steps
        return solve_ivp(lambda t, y: paper_rhs(y, u), (0.0, dt), x, rtol=1e-12, atol=1e-14).y[:, -1]

    return step


def casadi_map(dt: float):
    """One sample of (1) by a CasADi cvodes integrator over [0, dt] with u a parameter."""
    import casadi as ca

    x = ca.SX.sym("x", 5)
    u = ca.SX.sym("u", 2)
    h1 = ca.vertcat(1, 0, -x[1], -x[2] - x[0] * x[1], -x[1] ** 2)
    h2 = ca.vertcat(0, 1, x[0], x[0] ** 2, -x[2] + x[0] * x[1])
    opts = {"abstol": 1e-13, "reltol": 1e-12}  # CVODES' error control: far below the 1e-6 target
    F = ca.integrator("F", "cvodes", {"x": x, "p": u, "ode": h1 * u[0] + h2 * u[1]}, 0.0, dt, opts)
    return lambda xk, uk: np.asarray(F(x0=xk, p=uk)["xf"]).ravel()


def run_loop(ctrl, x0, t_max: float, propagate):
    """A user's sampled loop: measure, u = ctrl(x) once, hold u for dt, until done or t_max.

    Returns the states (the last one is the state at which the controller said done) and
    the inputs.
    """
    x = np.array(x0, dtype=float)
    xs, us = [x.copy()], []
    for _ in range(math.ceil(t_max / ctrl.dt)):
        u = np.asarray(ctrl(x), dtype=float)
        us.append(u)
        if ctrl.done:
            break
        x = propagate(x, u)
        xs.append(x.copy())
    return np.array(xs), np.array(us)


def discrete_plant(control, dt: float):
    """(1) sampled with a zero-order hold, as a discrete python-control system."""
    def updfcn(t, x, u, params):
        return x + dt * paper_rhs(x, u)  # exact ZOH sample map of (1)

    return control.nlsys(updfcn, None, inputs=["u[0]", "u[1]"], outputs=STATE_NAMES, states=5, dt=dt,
                         name="plant")


def nlsys_of(ctrl):
    return ctrl.as_nlsys() if hasattr(ctrl, "as_nlsys") else crosschain.as_nlsys(ctrl)


def python_control_run(ctrl, x0, t_max: float) -> tuple[np.ndarray, np.ndarray]:
    """input_output_response of plant + ctrl.as_nlsys().

    Returns the plant states, shape (len(T), 5), and the controller memory at each sample
    (the closed loop's remaining states), shape (len(T), len(ctrl.memory)).
    """
    import control

    cl = control.interconnect([discrete_plant(control, ctrl.dt), nlsys_of(ctrl)], inplist=[],
                              outlist=STATE_NAMES, name="closed_loop")
    T = np.arange(math.ceil(t_max / ctrl.dt) + 1) * ctrl.dt
    # the documented use: the plant's state, then the controller's fresh (zero) memory
    resp = control.input_output_response(cl, T, 0, X0=[np.asarray(x0, dtype=float), ctrl.memory])
    return resp.outputs.T, resp.states[5:].T


def seeded_states(n: int, seed: int = 9) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (n, 5))


def table(dt: float, n: int) -> str:
    """The Markdown table of docs/clients.md: every client from (51) and n seeded states, both gamma."""
    states = [np.array(crosschain.PAPER_X0), *seeded_states(n)]
    maps = {"ZOH": exact_zoh(dt), "solve_ivp": solve_ivp_map(dt), "CasADi cvodes": casadi_map(dt)}
    lines = [f"`python tools/clients.py --dt {dt:g} --n {n} --doc docs/clients.md`, dt = {dt:g} s:", "",
             "| client | state | γ | done at (s) | event-driven reach (s) | final ‖x‖∞ | wall (s) |",
             "|---|---|---|---|---|---|---|"]
    for gamma in (math.pi, 0.0):
        for i, x0 in enumerate(states):
            hyb = crosschain.simulate(x0, gamma=gamma, dense=False)
            t_max = 3.0 * hyb.t_final + 50 * dt
            label = "(51)" if i == 0 else f"seed 9 #{i - 1}"
            g = "π" if gamma else "0"
            for name, prop in maps.items():
                ctrl = crosschain.DigitalController(dt, gamma=gamma)
                t0 = time.perf_counter()
                xs, _ = run_loop(ctrl, x0, t_max, prop)
                wall = time.perf_counter() - t0
                t_done = (len(xs) - 1) * dt if ctrl.done else math.nan  # the sample that measured done
                lines.append(f"| {name} | {label} | {g} | {t_done:.2f} | {hyb.t_final:.2f} "
                             f"| {np.max(np.abs(xs[-1])):.2e} | {wall:.2f} |")
            if i == 0:
                t0 = time.perf_counter()
                ctrl = crosschain.DigitalController(dt, gamma=gamma)
                xs, mem = python_control_run(ctrl, x0, t_max)
                wall = time.perf_counter() - t0
                done = [k for k, m in enumerate(mem) if ctrl.done_of(m)]
                t_done = (done[0] - 1) * dt if done else math.nan  # memory k holds the step of sample k-1
                lines.append(f"| python-control | {label} | {g} | {t_done:.2f} | {hyb.t_final:.2f} "
                             f"| {np.max(np.abs(xs[-1])):.2e} | {wall:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=1e-2)
    p.add_argument("--n", type=int, default=2, help="seeded states besides (51)")
    p.add_argument("--doc", type=Path, default=None, help="Markdown page whose measured table is rewritten")
    a = p.parse_args(argv)
    text = table(a.dt, a.n)
    print(text)
    if a.doc:
        write_between(a.doc, "clients-measured", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
