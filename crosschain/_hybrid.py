"""The event-driven (hybrid) closed loop on the closed-form phases.

The law's decision at the start of each phase and the phase itself (its duration, end state
and, for the dense output, the state and input along it) come from the closed forms that
derive/phases.py emits: a travel along the loop is x(t) = Rot_theta x(r, d, phi0 + mu2 t, z1,
z2), every other phase has constant u and the affine flow x + t f(x, u) of (1). No numerical
integration (crosschain._closed; the spectral integrator this replaced is bench/hybrid_spectral.py,
the baseline of the bench and the reference of tests/test_closed.py).
"""

from __future__ import annotations

import numpy as np

from crosschain._closed import record, run_phases
from crosschain._feedback import SwitchedFeedback
from crosschain._trajectory import Recorder

__all__ = ["hybrid_run"]


def hybrid_run(K: SwitchedFeedback, x0: np.ndarray, dt: float, t_max: float, dense: bool,
               max_phases: int = 10_000) -> tuple[Recorder, bool, float, np.ndarray]:
    """Run the event-driven closed loop; returns (recorder, reached, t_final, x_final).

    ``reached`` is the law's verdict (Case 0: x on the origin within the law's tolerances);
    the caller judges the final state against its own tolerance.

    Raises
    ------
    RuntimeError
        When a phase has no finite duration.
    """
    run = run_phases(x0, alpha=K.alpha, gamma_index=K.gamma_index, theta=K.theta, eps=K.eps,
                     direction=K.direction, d2_point=K.d2_point, t_max=t_max, max_phases=max_phases,
                     unit_input=K.unit_input)
    return record(run, Recorder(), dt, dense), run.reached, run.t_final, run.x_final
