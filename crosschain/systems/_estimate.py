"""The plant's effective parameters and input gains, estimated from measured segments (least squares).

The steering plans on a model; the plant (a MuJoCo ball, a machine) differs from it. The systematic
part of the difference is a model with other parameters (the ball's effective radius, shorter than
its radius by the contacts' compression; a robot's link lengths) and other input gains (an actuator
that delivers 0.9 of its command). Each segment gives a measurement: the state before, the inputs
commanded, the state after. The estimate is the parameter vector whose model predicts the measured
ends best: Gauss-Newton on the residuals in the chart at the prediction (what ``tol`` is measured in),
each segment linearised at the estimate of its time and re-linearised when the estimate has moved,
with a weak prior at the nominal values that keeps unobserved directions where they were.
"""

from __future__ import annotations

import numpy as np

PRIOR = 0.1  # std of the prior on each relative parameter deviation: 10 %, the size of the errors expected
NOISE = 1e-7  # std of a residual the estimator assumes (chart units): only the prior's weight depends on it
STEP = 1e-6  # relative finite-difference step: the rollouts are exact or to ~1e-12, the curvature ~1
RELINEARISE = 1e-3  # a segment is linearised again when the estimate moved more than this (relative): its
# linearisation's error is then <= ~1e-6 of its motion (second order), well below what a plan needs (a model
# error eps costs a contraction ~3 eps), and measurement noise moves an estimate by less between updates
ITERATIONS = 6  # Gauss-Newton passes per update; it stops once a pass re-linearises no segment
INFORMATIVE = 1e-3  # a segment moving less than this fraction of the largest one adds ~1e-6 of its information
CONSISTENT = 1e-7  # a segment predicted to this fraction of its motion adds nothing the fit would use
RCOND = 1e-9  # curvature below this fraction of the largest: not fixed by the data (the finite differences'
# relative error STEP leaves ~STEP^2 = 1e-12 of the largest curvature in an exact null direction)
TRUST = 0.2  # the largest relative change of a parameter per Gauss-Newton pass
BOUNDS = (0.5, 2.0)  # an estimate stays within these factors of the nominal value (a diverging fit stops there)


def end_state(system, q0, t, u) -> np.ndarray:
    """The state at the end of a segment (u[k] held on [t[k], t[k+1]]) on the system's flow."""
    return system.rollout(q0, t, u)[-1]


def with_params(system, params: dict[str, float]):
    """The same kind of system with other parameter values."""
    return type(system)(**{**system.params, **params})


class ModelEstimator:
    """Least-squares estimate of a system's parameters and input gains from measured segments.

    Parameters
    ----------
    system : System
        The nominal model (its parameters are the prior's mean).
    params : sequence of str
        Which of ``system.params`` to estimate (the others stay nominal).
    gains : bool
        Estimate a gain per input (the plant moves as the model under ``gain * u``).
    """

    def __init__(self, system, *, params=(), gains: bool = True) -> None:
        self.nominal = system
        nominal = system.params
        unknown = [p for p in params if p not in nominal]
        if unknown:
            raise ValueError(f"estimate: {unknown} are not parameters of the system (it has {sorted(nominal)})")
        self.param_names = tuple(params)
        self.names = self.param_names + (("gain_u1", "gain_u2") if gains else ())
        self._scale = np.array([nominal[p] for p in self.param_names] + [1.0] * (2 if gains else 0))
        self.phi = np.zeros(len(self.names))  # relative deviations from nominal
        self._segments: list[dict] = []
        self._largest = 0.0  # the largest motion of a segment so far (chart units)
        self._model_cache: tuple[tuple, object] | None = None

    @property
    def values(self) -> dict[str, float]:
        """The current estimate by name (parameters, then gain_u1, gain_u2)."""
        return dict(zip(self.names, (self._scale * (1.0 + self.phi)).tolist(), strict=True))

    def model(self, phi=None):
        """The system with the estimated parameters (the gains are applied to the inputs, not here)."""
        phi = self.phi if phi is None else phi
        k = len(self.param_names)
        key = tuple(phi[:k].tolist())
        if self._model_cache is None or self._model_cache[0] != key:
            values = dict(zip(self.param_names, (self._scale[:k] * (1.0 + phi[:k])).tolist(), strict=True))
            self._model_cache = (key, with_params(self.nominal, values) if values else self.nominal)
        return self._model_cache[1]

    def gains(self, phi=None) -> np.ndarray:
        """The estimated input gains, shape (2,) (ones when gains are not estimated)."""
        phi = self.phi if phi is None else phi
        if len(self.names) == len(self.param_names):
            return np.ones(2)
        return 1.0 + phi[-2:]

    def predict(self, q0, t, u, phi=None) -> np.ndarray:
        """The end state the estimated plant reaches from q0 under the commanded inputs u on the grid t."""
        return end_state(self.model(phi), q0, t, np.asarray(u) * self.gains(phi))

    def update(self, q0, t, u, q1, predicted=None) -> None:
        """Add a measured segment (q0, commanded (t, u), measured end q1) and re-estimate.

        ``predicted``: the end the current estimate predicts (the plan's own prediction). A segment it
        predicts to CONSISTENT of its motion is left out: at the minimum of the fit already, it would
        not move the estimate, and its linearisation costs (parameters + 3) rollouts. So is a segment
        whose motion is below INFORMATIVE of the largest so far: its sensitivities scale with its motion,
        its information with their square (below 1e-6 of the largest segment's).
        """
        if not self.names or not len(u):
            return
        motion = float(np.max(np.abs(self.nominal.to_chart(q1, q0))))
        self._largest = max(self._largest, motion)
        if motion < INFORMATIVE * self._largest:
            return
        if predicted is not None:
            if np.max(np.abs(self.nominal.to_chart(q1, predicted))) <= CONSISTENT * motion:
                return
        self._segments.append({"q0": np.asarray(q0, float), "t": np.asarray(t, float),
                               "u": np.asarray(u, float), "q1": np.asarray(q1, float), "at": None})
        self._solve()

    def _linearise(self, seg: dict) -> None:
        base = self.nominal.to_chart(seg["q1"], self.predict(seg["q0"], seg["t"], seg["u"]))
        J = np.empty((base.size, self.phi.size))
        for j in range(self.phi.size):
            phi = self.phi.copy()
            phi[j] += STEP
            r = self.nominal.to_chart(seg["q1"], self.predict(seg["q0"], seg["t"], seg["u"], phi))
            J[:, j] = (r - base) / STEP
        seg.update(r=base, J=J, at=self.phi.copy())

    def _solve(self) -> None:
        low, high = BOUNDS[0] - 1.0, BOUNDS[1] - 1.0
        for _ in range(ITERATIONS):
            stale = [seg for seg in self._segments
                     if seg["at"] is None or np.max(np.abs(seg["at"] - self.phi)) > RELINEARISE]
            if not stale:  # the same linear problem as the last pass: its solution is the estimate
                return
            for seg in stale:
                self._linearise(seg)
            new = self._least_squares()
            if new is None:
                return
            step = float(np.max(np.abs(new - self.phi)))
            if step > TRUST:  # a longer step leaves the linearisation: go part of the way, re-linearise
                new = self.phi + (new - self.phi) * (TRUST / step)
            self.phi = np.clip(new, low, high)

    def _least_squares(self) -> np.ndarray | None:
        """argmin sum |r_k + J_k (phi - phi_k)|^2 / NOISE^2 + |phi|^2 / PRIOR^2 on the directions the data fix.

        A direction whose curvature is below RCOND of the largest is left at the nominal value: the
        fields of a system often depend on combinations of its parameters only (the body's on I_i / J_i,
        not on J3 at alpha = pi/2), and there the curvature is the finite differences' error, whose
        solution would be a step of any size.
        """
        A = np.zeros((self.phi.size, self.phi.size))
        b = np.zeros(self.phi.size)
        for seg in self._segments:
            A += seg["J"].T @ seg["J"]
            b += seg["J"].T @ (seg["J"] @ seg["at"] - seg["r"])
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            return None
        lam, V = np.linalg.eigh(A)
        keep = lam > RCOND * max(float(lam[-1]), 0.0)
        V = V[:, keep]
        return V @ ((V.T @ b) / (lam[keep] + (NOISE / PRIOR) ** 2))

    def reset(self) -> None:
        """Forget every segment; the estimate back to nominal."""
        self.phi = np.zeros(len(self.names))
        self._segments = []
        self._largest = 0.0


__all__ = ["ModelEstimator", "end_state", "with_params"]
