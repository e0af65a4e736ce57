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
# The input is drawn as held: ``u[k]`` on ``[t[k], t[k+1])``; the event-driven run dashed.

fig = plots.plot_sampled_run(ts, xs, us, reference=reference, tol=ctrl.tol, name="SciPy RK45 loop")
