"""
The digital controller in a solve_ivp loop
==========================================

``scipy.integrate.solve_ivp`` integrates the plant (1) over each sample with the controller's
input held: the loop a user writes around any ODE model. ``crosschain.DigitalController`` is
called exactly once per sample with the state at the sample instant. The event-driven run of
the same law (``crosschain.simulate``, exact switching) is drawn beside it for reference: the
sampled loop follows the same phases and then steers the residual in a few short cycles.
"""

import numpy as np
from scipy.integrate import solve_ivp

import crosschain
from crosschain import plots

dt = 1e-2  # sampling period [s]
ctrl = crosschain.DigitalController(dt, tol=1e-6)
x = np.array(crosschain.PAPER_X0)  # (51)
ts, xs, us = [0.0], [x], []
while not ctrl.done:
    u = ctrl(x)  # once per sample
    # (1) with u held over the sample; the solution is affine in t, so RK45 is exact up to rounding
    x = solve_ivp(lambda t, y, u=u: crosschain.f(y, u), (0.0, dt), x, rtol=1e-12, atol=1e-14).y[:, -1]
    ts.append(ts[-1] + dt)
    xs.append(x)
    us.append(u)
ts, xs, us = np.array(ts), np.array(xs), np.array(us)
reference = crosschain.simulate(crosschain.PAPER_X0)  # event-driven, exact phases
t_done = ts[len(us) - 1]  # the sample at which the controller measured max|x_i| <= tol
print(f"done at t = {t_done:.2f} s ({ctrl.cycle} cycles), max|x_i| = {np.abs(xs[-1]).max():.1e}; "
      f"the event-driven run reaches the origin at {reference.t_final:.2f} s")

# %%
# State, input and distance to the origin
# ---------------------------------------
# The input is drawn as held: ``u[k]`` on ``[t[k], t[k+1])``.

import matplotlib.pyplot as plt

plots.use_style()
fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for i in range(5):
    a1.plot(ts, xs[:, i], color=f"C{i}", label=f"$x_{i + 1}$")
    a1.plot(reference.t, reference.x[:, i], color=f"C{i}", lw=0.6, ls="--")
a1.set_ylabel("$x_i$ [-]")
a1.set_title("SciPy RK45 loop (solid) and the event-driven run (dashed)")
a1.legend(ncol=5)
a2.step(ts[:-1], us[:, 0], where="post", color="C0", label="$u_1$, SciPy loop")
a2.step(ts[:-1], us[:, 1], where="post", color="C3", label="$u_2$, SciPy loop")
a2.plot(reference.t, reference.u[:, 0], color="C0", lw=0.6, ls="--", label="$u_1$, event-driven")
a2.plot(reference.t, reference.u[:, 1], color="C3", lw=0.6, ls="--", label="$u_2$, event-driven")
a2.set_ylabel("$u_i$ [1/s]")
a2.legend(ncol=2)
a3.semilogy(ts, np.abs(xs).max(axis=1), color="k", label="SciPy loop")
a3.axhline(ctrl.tol, color="tab:red", lw=0.8, ls=":", label=f"tolerance {ctrl.tol:g}")
a3.set_ylabel(r"$\max_i |x_i|$ [-]")
a3.set_xlabel("$t$ [s]")
a3.legend()
