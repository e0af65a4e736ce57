"""The switched state feedback of Section III-D, on the generated (derived) law.

The case selection, the signs of mu1 and the travel directions are generated
from the derived dynamics by derive/law.py; this module only chooses the
tolerances that make the switching sets {phi = const}, {z = 0}, {r = 0} usable
in floating point, and packages the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from crosschain._core import scalar
from crosschain._core.design import Design, DesignFields, design_from, fixed_design
from crosschain._core.kernels import LAW_FIELDS, PLAN_COST_NAMES, RATE_NAMES, by_gamma
from crosschain._core.modes import MODE_NAMES
from crosschain._core.unit import unit_inputs
from crosschain._core.validate import (
    MAX_SIZE,
    as_array,
    check_switching_tol,
    check_tolerance_scale,
    homogeneous_size,
    one_state,
    positive,
)

HALF_PI = 0.5 * math.pi


def next_set(psi: float, direction: float, eps: float) -> float:
    """The next switching set psi = k pi/2 (D1, D2, phi = gamma) strictly ahead of psi, beyond
    the tolerance eps, in the direction of travel (sign of mu2)."""
    k = psi / HALF_PI
    if direction > 0:
        return (math.floor(k + 2 * eps / HALF_PI) + 1) * HALF_PI
    return (math.ceil(k - 2 * eps / HALF_PI) - 1) * HALF_PI


@dataclass(frozen=True)
class LawOutput:
    """What the law decides at a batch of states (leading axis n).

    Attributes
    ----------
    case : numpy.ndarray of int, shape (n,)
        Case 0-4 of Section III-D.
    mode : numpy.ndarray of int, shape (n,)
        Mode of the law (values of crosschain.Mode; MODE_NAMES[mode] names it).
    mu : numpy.ndarray, shape (n, 2)
        New inputs of (27) as the paper's law picks them; zero in the modes that act on u
        directly (0, 1, 6). Not rescaled by ``unit_input`` (their signs name the phase).
    u : numpy.ndarray, shape (n, 2)
        Inputs of (1); with ``design.unit_input`` the law's u / ||u||_2 (0 at the origin).
    psi : numpy.ndarray, shape (n,)
        phi - gamma in (-pi, pi]; +-pi at the far end of D1, by the law's branch.
    r, d : numpy.ndarray, shape (n,)
        Loop size and offset (13)-(14) of the pre-rotated state.
    z1, z2 : numpy.ndarray, shape (n,)
        Integral invariants; z1 on the branch the law uses at the far end.
    branch : numpy.ndarray, shape (n,)
        sgn(x4_bar): the side of the far end of D1 where z1 = 0 is reachable.
    r_target : numpy.ndarray, shape (n,)
        Loop size that mode 7 (enlarge) and mode 6 (exit from D) steer r to.
    """

    case: np.ndarray  # (n,) int, 0-4 as in Section III-D
    mode: np.ndarray  # (n,) int, index into MODE_NAMES
    mu: np.ndarray  # (n, 2), zero in the modes realised in u directly (0, 1, 6)
    u: np.ndarray  # (n, 2) inputs of (1)
    psi: np.ndarray  # (n,) phi - gamma in (-pi, pi], +-pi at the far end by branch
    r: np.ndarray
    d: np.ndarray
    z1: np.ndarray  # z1 on the branch the law uses
    z2: np.ndarray
    branch: np.ndarray  # sgn(x4_bar): side of the far end of D1
    r_target: np.ndarray  # loop size that mode 7 (enlarge) and mode 6 (exit from D) steer r to


class SwitchedFeedback(DesignFields):
    """Static switched feedback u = K(x) of Section III-D (corrected).

    This is the paper's object, and it is discontinuous: its switching sets (psi in
    {0, +-pi/2, +-pi}, z1 = 0, z2 = 0, r = 0, x2_bar = 0) have zero width. A solution of the
    closed loop holds each mode until the trajectory reaches the set that ends it, so it
    needs an **event-driven simulation**: ``crosschain.simulate`` (exact phases), or
    ``crosschain.switching_events`` / ``crosschain.solve_switched`` (solve_ivp, one call
    per phase, restarted at each event). Evaluated in a zero-order-hold loop, or inside an
    ODE solver's right-hand side, u = K(x) steps over the sets and never reaches the origin
    (docs/clients.md). For a controller sampled at dt, use ``crosschain.DigitalController``.

    Parameters
    ----------
    design : Design, optional
        The law's design choices (alpha, gamma, theta, plan, unit_input), with theta fixed.
        Without it, the keywords below build one (the paper's law, unit_input False). With
        ``design.unit_input`` the feedback returns K(x) / ||K(x)||_2 (0 at the origin): the
        same modes and switching sets, ||u|| = 1.
    alpha : float
        Aspect ratio of the figure-8 loop (14), in [0.01, 50] (``crosschain.ALPHA_RANGE``).
    gamma : {0, pi}
        Final reference of phi (43).
    theta : float
        Pre-rotation angle (34): the law acts on Rot_theta^-1 x (36)-(39).
    direction : {0, 1, -1}
        Direction of travel on the loop to the far end of D1: +1 (-1) steers z1 at
        psi = phi - gamma = +pi (-pi); 0 lets the law's cost choose (nearer end, or the end
        that needs no smaller loop, or enlarging the loop first).
    d2_point : {0, 1, -1}
        Point of D2 where z2 is steered: +1 (-1) only at psi = +pi/2 (-pi/2); 0 uses the
        nearer point. Its side sets the sign of d_dot there, hence the Case 1 time.
    tol : float
        Switching-set tolerance: |phi - phi_set| <= tol, r <= tol * scale and
        |z| <= tol * scale^3 count as on the set.
    scale : float
        Size of the states the law will see (tolerances follow the dilation of (1)).

    Every parameter is keyword-only; ``design`` and the loose design keywords are exclusive.

    Examples
    --------
    >>> import crosschain
    >>> K = crosschain.SwitchedFeedback(alpha=1.0, gamma=0.0)
    >>> int(K.case([1.0, 0.0, 0.0, 0.0, 0.0]))
    2
    """

    def __init__(self, *, design: Design | None = None, alpha: float = 1.0, gamma: float = math.pi,
                 theta: float = 0.0, direction: int = 0, d2_point: int = 0, tol: float = 1e-9,
                 scale: float = 1.0) -> None:
        self.design = design = fixed_design("SwitchedFeedback", design, alpha=alpha, gamma=gamma, theta=theta,
                                            direction=direction, d2_point=d2_point)
        self.tol = check_switching_tol(tol)
        self.scale = check_tolerance_scale(scale)
        self.eps = (self.tol, self.tol * self.scale, self.tol * self.scale**3)
        self._law = by_gamma("law", design.gamma)

    @classmethod
    def for_initial_state(cls, x0, *, design: Design | None = None, alpha: float = 1.0,
                          gamma: float = math.pi, theta: float | None = None, direction: int = 0,
                          d2_point: int = 0, tol: float = 1e-11) -> SwitchedFeedback:
        """The feedback a simulation from x0 uses: theta of (34) (unless fixed) and tolerances
        scaled to the homogeneous size of x0.

        Parameters
        ----------
        x0 : array_like, shape (5,)
            Initial state.
        design : Design, optional
            The design; theta None is fixed by (34) at x0. Exclusive with the loose keywords.
        alpha, gamma, theta, direction, d2_point
            The design's fields when ``design`` is not given (theta None: (34)).
        tol : float
            Switching-set tolerance at unit size.

        Returns
        -------
        SwitchedFeedback
        """
        xs = one_state(x0)
        design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction, d2_point=d2_point)
        return cls(design=design._for_valid_state(xs), tol=tol, scale=1.0 + homogeneous_size(xs))

    def with_eps(self, eps_phi: float, eps_r: float, eps_z: float) -> SwitchedFeedback:
        """A copy with explicit tolerances (the sampled realisation widens them with dt)."""
        out = SwitchedFeedback(design=self.design, tol=self.tol, scale=self.scale)
        out.eps = (positive(eps_phi, "eps_phi"), positive(eps_r, "eps_r"), positive(eps_z, "eps_z"))
        return out

    def law(self, x) -> LawOutput:
        """Evaluate the whole law at a batch of states (shape (n, 5) or (5,) -> n = 1)."""
        xl = scalar.floats(x, 5)
        if xl is not None:  # one state: the generated scalar kernel (same law, no array overhead)
            xs = np.array([xl])
            out = np.array([scalar.law(self.gamma_index, xl, self.alpha, self.theta, self.eps, self.direction,
                                          self.d2_point)])
        else:
            xs, _ = as_array(x, "x", 5)
            with np.errstate(over="ignore", invalid="ignore"):
                out = self._law(np.atleast_2d(xs), self.alpha, self.theta, *self.eps, self.direction, self.d2_point)
        if not np.all(np.isfinite(out)):  # finite x, yet beyond double precision: never a silent NaN
            bad = int(np.nonzero(~np.all(np.isfinite(out), axis=1))[0][0])
            raise ValueError(f"x: the law overflows at state {bad} (homogeneous size "
                             f"{homogeneous_size(np.atleast_2d(xs)[bad]):.3g}; at most {MAX_SIZE:g} can be steered)")
        col = {k: out[:, i] for i, k in enumerate(LAW_FIELDS)}
        u = unit_inputs(out[:, 4:6]) if self.design.unit_input else out[:, 4:6].copy()
        return LawOutput(
            case=col["case"].astype(int), mode=col["mode"].astype(int),
            mu=out[:, 2:4].copy(), u=u, psi=col["psi"], r=col["r"],
            d=col["d"], z1=col["z1"], z2=col["z2"], branch=col["branch"],
            r_target=col["r_target"])

    @property
    def rates(self) -> dict[str, float]:
        """The derived rates of the law at its switching sets for this alpha and gamma.

        Generated (``crosschain_rates_<g0|gpi>``, derive/law.py ``switching_rates``):
        ``x4_far_per_r3`` (|x4 - z1| = k4 r^3 at the far end of D1), ``z1_far``, ``z2_far``
        (|z_dot| / (|mu1| r^2) there), ``z2_d2`` (at D2), ``d_d2`` (|d_dot| / |mu1| at D2),
        ``c_far_plus``, ``c_far_minus`` (dz2 = c (r_to^3 - r_from^3) when r moves at the far end).
        """
        values = by_gamma("rates", self.gamma)(self.alpha)
        return {k: float(v) for k, v in zip(RATE_NAMES, values, strict=True)}

    def plan_cost(self, x) -> dict[str, np.ndarray]:
        """The law's own estimate of each plan's time at x and the plan it picks.

        Generated (``crosschain_plan_cost_<g0|gpi>``: the steps of the law that choose):
        ``cost_near``, ``cost_consistent``, ``cost_grow``, ``choice`` (0 near end of D1,
        1 consistent end, 2 enlarge the loop first), ``r_near``, ``r_consistent``, ``r_grow``
        (the loop sizes they steer r to), ``cost_d2``, ``cost_grow_d2``, ``grow2``. Arrays of
        shape (n,) for a batch x of shape (n, 5), floats for one state.
        """
        xs, single = as_array(x, "x", 5)
        out = by_gamma("plan_cost", self.gamma)(np.atleast_2d(xs), self.alpha, self.theta, self.direction,
                                                self.d2_point)
        return {k: (float(out[0, i]) if single else out[:, i]) for i, k in enumerate(PLAN_COST_NAMES)}

    def __call__(self, x) -> np.ndarray:
        """u = K(x), shape (2,) for one state or (n, 2) for a batch."""
        xl = scalar.floats(x, 5)
        if xl is not None:
            u = np.array(scalar.law(self.gamma_index, xl, self.alpha, self.theta, self.eps, self.direction,
                                       self.d2_point)[4:6])
            if np.all(np.isfinite(u)):
                return unit_inputs(u) if self.design.unit_input else u
            return self.law(np.array([xl])).u[0]  # raises the ValueError that names the overflow
        xs, single = as_array(x, "x", 5)
        u = self.law(xs).u
        return u[0] if single else u

    def case(self, x):
        """Case 0-4 of Section III-D: an int for one state, an int array for a batch."""
        xl = scalar.floats(x, 5)
        if xl is not None:
            return int(scalar.law(self.gamma_index, xl, self.alpha, self.theta, self.eps, self.direction,
                                     self.d2_point)[0])
        xs, single = as_array(x, "x", 5)
        c = self.law(xs).case
        return int(c[0]) if single else c

    def __repr__(self) -> str:
        unit = ", unit_input=True" if self.unit_input else ""
        return (f"SwitchedFeedback(alpha={self.alpha}, gamma={self.design.gamma!r}, theta={self.theta}, "
                f"direction={self.direction}, d2_point={self.d2_point}{unit}, tol={self.tol}, scale={self.scale})")


__all__ = ["MODE_NAMES", "LawOutput", "SwitchedFeedback", "homogeneous_size", "next_set"]
