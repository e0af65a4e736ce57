"""
The digital controller under measurement noise
==============================================

``crosschain.DigitalController`` evaluates the law once per sample, as a microcontroller would.
Here it runs in a plain loop: a zero-order hold on (1), integrated by classical Runge-Kutta
(4 steps per sample), with Gaussian noise on every measurement (seeded) and the inputs limited
to ``|u_i| <= 2``. The controller's tolerance is set above the noise: no controller can tell states
apart that the noise does not.
"""

import math

import numpy as np

import crosschain
from crosschain import plots

DT = 1e-2  # sampling period [s]
NOISE = 1e-5  # standard deviation of the measurement noise
TOL = 1e-3  # done once max |x_i| <= TOL is measured, well above the noise
U_MAX = 2.0  # |u_i| <= U_MAX at every sample
T_MAX = 30.0  # [s]


def hold(x, u, dt, substeps=4):
    """x after dt under the constant input u: RK4 on (1)."""
    h = dt / substeps
    for _ in range(substeps):
        k1 = crosschain.f(x, u)
        k2 = crosschain.f(x + 0.5 * h * k1, u)
        k3 = crosschain.f(x + 0.5 * h * k2, u)
        k4 = crosschain.f(x + h * k3, u)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


rng = np.random.default_rng(0)
ctrl = crosschain.DigitalController(DT, alpha=1.0, gamma=math.pi, tol=TOL, u_max=U_MAX)
x = np.array(crosschain.PAPER_X0, dtype=float)
ts, xs, us = [0.0], [x], []
for k in range(int(T_MAX / DT)):
    u = ctrl(x + NOISE * rng.standard_normal(5))  # the controller sees the noisy measurement
    if ctrl.done:
        break
    x = hold(x, u, DT)
    ts.append((k + 1) * DT)
    xs.append(x)
    us.append(u)
ts, xs, us = np.array(ts), np.array(xs), np.array(us)
print(f"done: {ctrl.done} at t = {ts[-1]:.2f} s; max|x_i| = {np.max(np.abs(xs[-1])):.2e}")
print(f"tolerance {TOL:g}, noise {NOISE:g}, dt {DT:g} s, largest |u_i| {np.abs(us).max():.3f} <= {U_MAX:g}")

# %%
# State, limited input and distance to the origin
# -----------------------------------------------
# The input is drawn as held on each sample, with its limit; the distance to the origin against
# the tolerance and the noise level.

fig = plots.plot_sampled_run(ts, xs, us, tol=TOL, u_max=U_MAX, noise=NOISE,
                             name=f"noisy loop, dt = {DT:g} s")
