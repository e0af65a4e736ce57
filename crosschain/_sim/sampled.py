"""simulate(method="sampled"): the DigitalController on the exact zero-order-hold plant.

The controller (crosschain._law.digital) is called once per sample with the plant state;
its input is held for dt, over which (1) is integrated exactly (its flow is affine in t
for constant u). The run is reached only when max|x_i| <= tol was measured; a run that
has not reached tol by t_max says so. Every mode change is an event (a travel that
continues past a switching set keeps its mode and is not one).
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._core.modes import Mode
from crosschain._law.digital import MEMORY_FIELDS, DigitalController
from crosschain._model.dynamics import mu_to_u
from crosschain._model.flow import flow_constant_input

# z allowance of the controller's travels (derive/digital.py Z_DRIFT): a quarter loop held at
# the mid-sample phi drifts z by at most 1.5 h^2 (alpha + alpha^2) r^3 (h the angle per
# sample; tests/test_simulate.py), and 4 quarter loops follow a z correction
Z_DRIFT = 8.0
I_SIGN = MEMORY_FIELDS.index("sign")  # the sign of the phase's input: mu2 on a travel
SAMPLED_TOL = 1e-6  # the default tol of DigitalController and of simulate(method="sampled")


def held_input(xi: np.ndarray, mu: np.ndarray, alpha: float, dt: float, travel: bool) -> np.ndarray:
    """u_bar held for one sample from xi: (27) at xi, or on a travel at the mid-sample phi.

    The hold the generated controller uses on travels (mu = (0, +-1)): u varies along the
    loop; evaluated at the middle of the sample it follows it to second order, so z
    drifts by O(dt^2) per loop, not O(dt).
    """
    if travel:
        xi = xi.copy()
        xi[2] += 0.5 * dt * mu[1]
    return mu_to_u(xi, mu, alpha)


def sampled_run(K, x0: np.ndarray, dt: float, t_max: float, rec, dense: bool = True, tol: float = SAMPLED_TOL):
    """Run the DigitalController of K's design on the exact ZOH plant.

    Returns (recorder, reached, t_final, x_final); reached only when max|x_i| <= tol.
    """
    ctrl = DigitalController(dt, design=K.design, tol=tol)
    x = np.array(x0, dtype=float)
    n_steps = math.ceil(t_max / dt - 1e-9)
    zero = np.zeros(2)
    for k in range(n_steps + 1):
        t = k * dt
        u = ctrl(x) if k < n_steps else zero
        mode = ctrl.mode
        # a travel's direction, so that a reversal counts as a switch (Recorder.switch)
        rec.switch(t, mode, float(ctrl.memory[I_SIGN]) if mode == Mode.TRAVEL else 0.0)
        if ctrl.done:
            rec.add(t, x, zero, zero, 0)
            return rec, True, t, x
        if k == n_steps:
            break
        if dense or rec.last_added != (mode, len(rec.events)):
            rec.add(t, x, u, zero, mode)  # without dense output: the first sample of each mode only
            rec.last_added = (mode, len(rec.events))
        x = flow_constant_input(x, u, dt)
    rec.add(n_steps * dt, x, zero, zero, ctrl.mode)
    return rec, False, math.nan, x
