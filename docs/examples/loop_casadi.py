"""
The digital controller in a CasADi integrator loop
==================================================

A CasADi ``integrator`` (SUNDIALS' CVODES) propagates the plant (1) over one sample with the
input as a parameter: the loop of an MPC or estimation code that already models its plant in
CasADi. The vector fields are typed in from Section II-A of the paper. The controller is called
once per sample; the event-driven run of the same law is drawn beside it for reference.
"""

import casadi
import numpy as np

import crosschain
from crosschain import plots

dt = 1e-2  # sampling period [s]
xs_ = casadi.SX.sym("x", 5)
us_ = casadi.SX.sym("u", 2)
x1, x2, x3 = xs_[0], xs_[1], xs_[2]
h1 = casadi.vertcat(1, 0, -x2, -x3 - x1 * x2, -(x2**2))  # (1), Section II-A
h2 = casadi.vertcat(0, 1, x1, x1**2, -x3 + x1 * x2)
F = casadi.integrator("F", "cvodes", {"x": xs_, "p": us_, "ode": h1 * us_[0] + h2 * us_[1]}, 0.0, dt,
                      {"abstol": 1e-13, "reltol": 1e-12})

ctrl = crosschain.DigitalController(dt, tol=1e-6)
x = np.array(crosschain.PAPER_X0)  # (51)
ts, xs, us = [0.0], [x], []
while not ctrl.done:
    u = ctrl(x)  # once per sample
    x = np.asarray(F(x0=x, p=u)["xf"]).ravel()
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

fig = plots.plot_sampled_run(ts, xs, us, reference=reference, tol=ctrl.tol, name="CasADi integrator loop")
