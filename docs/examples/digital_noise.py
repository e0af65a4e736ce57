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

import matplotlib.pyplot as plt

plots.use_style()
fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for j in range(5):
    a1.plot(ts, xs[:, j], color=f"C{j}", label=f"$x_{j + 1}$")
a1.legend(ncol=5)
a1.set_ylabel("$x_i$ [-]")
a1.set_title(f"zero-order hold, dt = {DT:g} s, measurement noise {NOISE:g}, $|u_i| \\leq {U_MAX:g}$")
a2.step(ts[:-1], us[:, 0], where="post", color="C0", label="$u_1$")
a2.step(ts[:-1], us[:, 1], where="post", color="C3", label="$u_2$")
for bound in (U_MAX, -U_MAX):
    a2.axhline(bound, color="k", lw=0.8, ls="--")
a2.set_ylabel("$u_i$ [1/s]")
a2.legend(ncol=2, title=f"limit $\\pm${U_MAX:g} dashed")
a3.semilogy(ts, np.abs(xs).max(axis=1), color="k", label=r"$\max_i |x_i|$")
a3.axhline(TOL, color="tab:red", lw=0.8, ls=":", label=f"tolerance {TOL:g}")
a3.axhline(NOISE, color="0.5", lw=0.8, ls="-.", label=f"noise {NOISE:g}")
a3.set_ylabel(r"$\max_i |x_i|$ [-]")
a3.set_xlabel("$t$ [s]")
a3.legend()
