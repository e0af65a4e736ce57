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
# The input is the controller's output at each sample, held until the next one; the
# event-driven run dashed.

fig = plots.plot_sampled_run(T, xs, us, reference=reference, tol=ctrl.tol, name="python-control")
