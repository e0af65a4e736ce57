"""The steering method before the shortest plans (main at fa283b5): the baseline of bench/steer.py.

Each local iteration steers (1) with the switched law (alpha 1, gamma pi; crosschain.simulate,
dense hybrid output) from the dilated error, averages the travel inputs on the grid dt and applies
them to the sphere; far from the target, the global phase of straight rolls (a Newton lead roll and
Euler rolls). Kept verbatim, only SteerResult reduced to (t, u, reached); the chart and the global
phase, whose code the package still has unchanged, are imported from it; the sphere's flow of that
commit is kept too (``OldSphere``: NumPy arrays a segment, ~40 us), so that the bench times and
measures the method it replaces in the same run.
"""

from __future__ import annotations

import math

import numpy as np

from crosschain._law.feedback import homogeneous_size
from crosschain._model.rotation import quat_mul
from crosschain.systems import RollingSphere
from crosschain.systems._normal_form import law_inputs
from crosschain.systems._sphere import normal_form_state  # the chart and the global phase are the same
from crosschain.systems._sphere_rolls import global_phase  # code as at fa283b5: the method's, not copies
from crosschain.systems._system import System

WEIGHTS = np.array([1.0, 1.0, 2.0, 3.0, 3.0])
LOCAL_SIZE = 1.5


class OldSphere(RollingSphere):
    """RollingSphere with the flow of fa283b5 (NumPy arrays a segment; the plans' rollouts were most of their cost)."""

    def flow(self, q, u, h) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        u = np.asarray(u, dtype=float)
        speed = math.hypot(u[0], u[1])
        out = q.copy()
        out[:2] = q[:2] + h * u
        if speed == 0.0:
            return out
        half = 0.5 * speed * h / self.radius
        axis = np.array([-u[1], u[0], 0.0]) / speed
        rot = np.concatenate([[math.cos(half)], math.sin(half) * axis])
        quat = quat_mul(rot, q[2:])
        out[2:] = quat / np.linalg.norm(quat)
        return out

    _flow = flow  # the System base's rollout calls _flow (crosschain.systems.System)

    # one flow a hold, as at that commit (RollingSphere's own rollout is a prefix product of rotations)
    _rollout = System._rollout


def normal_form_inputs(xi, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The switched law's plan from xi (the plan of fa283b5: crosschain.systems._normal_form.law_inputs)."""
    size = homogeneous_size(xi)
    h, v = law_inputs(xi / size**WEIGHTS, dt)
    return size * h, v


def steer(system: RollingSphere, q0, q_target, *, dt: float = 1e-2, tol: float = 1e-8,
          max_iterations: int = 40) -> tuple[np.ndarray, np.ndarray, bool]:
    """The old steer on valid arguments (the bench's states): (t, u, reached), on the old flow."""
    system = OldSphere(radius=system.radius)
    q0 = system.state(q0, "q0")
    qt = system.state(q_target, "q_target")
    rho = system.radius

    holds: list[np.ndarray] = []
    inputs: list[np.ndarray] = []
    states = [q0[None, :]]
    q = q0
    errors = [system.errors(q, qt)]
    sizes = []
    phases: list[str] = []
    global_done = False

    def size_of(state) -> float:
        xi = normal_form_state(system, state, qt)
        return math.nan if xi is None else homogeneous_size(xi)

    sizes.append(size_of(q))
    for _ in range(max_iterations):
        pos, ang = errors[-1]
        if pos <= tol and ang <= tol:
            break
        size = sizes[-1]
        plan = None
        if math.isfinite(size) and (size <= LOCAL_SIZE or global_done):
            xi = normal_form_state(system, q, qt)
            try:
                h, v = normal_form_inputs(xi, dt)
            except RuntimeError:  # the law did not reach the origin of (1): try the global phase instead
                h = None
            if h is not None:
                t_grid = np.concatenate([[0.0], np.cumsum(h)])
                cand = system.rollout(q, t_grid, rho * v)
                new_size = size_of(cand[-1])
                if global_done or (math.isfinite(new_size) and new_size < size):
                    plan = (h, rho * v, cand, "local")
        if plan is None:
            if global_done:
                break
            h, u = global_phase(system, q, qt)
            t_grid = np.concatenate([[0.0], np.cumsum(h)])
            plan = (h, u, system.rollout(q, t_grid, u), "global")
            global_done = True
        h, u, cand, phase = plan
        holds.append(h)
        inputs.append(u)
        states.append(cand[1:])
        q = cand[-1]
        phases.append(phase)
        errors.append(system.errors(q, qt))
        sizes.append(size_of(q))

    h_all = np.concatenate(holds) if holds else np.zeros(0)
    u_all = np.concatenate(inputs) if inputs else np.zeros((0, 2))
    t = np.concatenate([[0.0], np.cumsum(h_all)])
    pos, ang = errors[-1]
    return t, u_all, bool(pos <= tol and ang <= tol)


