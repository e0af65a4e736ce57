"""
The digital controller in python-control
========================================

``ctrl.as_nlsys()`` is the controller as a discrete-time ``control.NonlinearIOSystem`` whose
state is the controller's memory; interconnected with a sampled plant, ``input_output_response``
runs the closed loop (``pip install 'crosschain[control]'``). The initial state of the closed
loop is the plant's state followed by the controller's memory, which starts at zeros ("not
started"): ``X0=[x0, ctrl.memory]``.
"""

import control
import numpy as np

import crosschain
from crosschain import plots

dt = 1e-2  # sampling period [s]
ctrl = crosschain.DigitalController(dt, tol=1e-6)


def zoh(t, x, u, params):
    """(1) over one sample with u held: exact, the flow under a constant input is affine in t."""
    return crosschain.flow_constant_input(x, u, dt)


states = [f"x[{i}]" for i in range(5)]
plant = control.nlsys(zoh, None, inputs=["u[0]", "u[1]"], outputs=states, states=5, dt=dt, name="plant")
closed = control.interconnect([plant, ctrl.as_nlsys()], inplist=[], outlist=[*states, "u[0]", "u[1]"])
T = np.arange(901) * dt  # 9 s
resp = control.input_output_response(closed, T, 0, X0=[crosschain.PAPER_X0, ctrl.memory])
xs, us = resp.outputs[:5].T, resp.outputs[5:].T
done = np.flatnonzero(np.abs(xs).max(axis=1) <= ctrl.tol)
reference = crosschain.simulate(crosschain.PAPER_X0)  # event-driven, exact phases
print(f"max|x_i| <= {ctrl.tol:g} from t = {T[done[0]]:.2f} s on; max|x_i| at 9 s: {np.abs(xs[-1]).max():.1e}; "
      f"the event-driven run reaches the origin at {reference.t_final:.2f} s")

# %%
# State, input and distance to the origin
# ---------------------------------------
# The input is the controller's output at each sample, held until the next one.

import matplotlib.pyplot as plt

plots.use_style()
fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for i in range(5):
    a1.plot(T, xs[:, i], color=f"C{i}", label=f"$x_{i + 1}$")
    a1.plot(reference.t, reference.x[:, i], color=f"C{i}", lw=0.6, ls="--")
a1.set_ylabel("$x_i$ [-]")
a1.set_title("python-control closed loop (solid) and the event-driven run (dashed)")
a1.legend(ncol=5)
a2.step(T, us[:, 0], where="post", color="C0", label="$u_1$, python-control")
a2.step(T, us[:, 1], where="post", color="C3", label="$u_2$, python-control")
a2.plot(reference.t, reference.u[:, 0], color="C0", lw=0.6, ls="--", label="$u_1$, event-driven")
a2.plot(reference.t, reference.u[:, 1], color="C3", lw=0.6, ls="--", label="$u_2$, event-driven")
a2.set_ylabel("$u_i$ [1/s]")
a2.legend(ncol=2)
a3.semilogy(T, np.maximum(np.abs(xs).max(axis=1), 1e-17), color="k", label="python-control")
a3.axhline(ctrl.tol, color="tab:red", lw=0.8, ls=":", label=f"tolerance {ctrl.tol:g}")
a3.set_ylabel(r"$\max_i |x_i|$ [-]")
a3.set_xlabel("$t$ [s]")
a3.legend()
