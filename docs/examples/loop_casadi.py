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
# The input is drawn as held: ``u[k]`` on ``[t[k], t[k+1])``.

import matplotlib.pyplot as plt

plots.use_style()
fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for i in range(5):
    a1.plot(ts, xs[:, i], color=f"C{i}", label=f"$x_{i + 1}$")
    a1.plot(reference.t, reference.x[:, i], color=f"C{i}", lw=0.6, ls="--")
a1.set_ylabel("$x_i$ [-]")
a1.set_title("CasADi integrator loop (solid) and the event-driven run (dashed)")
a1.legend(ncol=5)
a2.step(ts[:-1], us[:, 0], where="post", color="C0", label="$u_1$, CasADi loop")
a2.step(ts[:-1], us[:, 1], where="post", color="C3", label="$u_2$, CasADi loop")
a2.plot(reference.t, reference.u[:, 0], color="C0", lw=0.6, ls="--", label="$u_1$, event-driven")
a2.plot(reference.t, reference.u[:, 1], color="C3", lw=0.6, ls="--", label="$u_2$, event-driven")
a2.set_ylabel("$u_i$ [1/s]")
a2.legend(ncol=2)
a3.semilogy(ts, np.abs(xs).max(axis=1), color="k", label="CasADi loop")
a3.axhline(ctrl.tol, color="tab:red", lw=0.8, ls=":", label=f"tolerance {ctrl.tol:g}")
a3.set_ylabel(r"$\max_i |x_i|$ [-]")
a3.set_xlabel("$t$ [s]")
a3.legend()
