"""The switched law's free design choices, as one frozen value every layer carries."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from crosschain._core.modes import Gamma
from crosschain._core.validate import ALPHA_RANGE, check_alpha, flag, one_state, plan_sign, real

__all__ = ["ALPHA_RANGE", "Design", "DesignFields", "angle34", "check_alpha", "design_from", "fixed_design"]


def angle34(xs: np.ndarray) -> float:
    """theta of (34) for a validated state (prerotation_angle without the check)."""
    return float(math.atan2(xs[1], xs[0])) if (xs[0] != 0.0 or xs[1] != 0.0) else 0.0


@dataclass(frozen=True, kw_only=True)
class Design:
    """The free design choices of the switched law of Section III-D (frozen, keyword-only).

    Attributes
    ----------
    alpha : float
        Aspect ratio of the figure-8 loop (14), in ALPHA_RANGE = [0.01, 50].
    gamma : Gamma or {0, pi, "0", "pi"}
        Final reference of phi (43); stored as a :class:`Gamma`.
    theta : float or None
        Pre-rotation angle (34)-(39); None: the angle (34) of the first state the law sees
        (``for_state``).
    direction : {0, 1, -1}
        Direction of travel on the loop to the far end of D1 (psi = direction * pi); 0 lets
        the law's cost choose.
    d2_point : {0, 1, -1}
        Point of D2 (psi = d2_point * pi/2) where z2 is steered; 0: the nearer one.
    unit_input : bool
        False (default): the paper's law, u = K(x) with each phase at |mu| = 1, so ||u||
        differs between phases. True: the unit-input law u = K(x) / ||K(x)||_2 (0 where
        K(x) = 0, i.e. at the origin): the same switching sets, modes and path, run at
        ||u|| = 1 throughout. (1) is driftless, so this is a time reparametrization,
        dt_unit = ||K(x)|| dt_law (docs/control_law.md); the inputs are then no longer in
        {0, +-1}.

    Raises
    ------
    ValueError
        Naming the field, on any invalid value.

    Examples
    --------
    >>> from crosschain import Design
    >>> Design(alpha=2.0, gamma="0").for_state([1.0, 1.0, 0.0, 0.0, 0.0]).theta
    0.7853981633974483
    """

    alpha: float = 1.0
    gamma: Gamma = Gamma.PI
    theta: float | None = None
    direction: int = 0
    d2_point: int = 0
    unit_input: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__  # frozen: normalise the fields once, here
        set_(self, "alpha", check_alpha(self.alpha))
        set_(self, "gamma", Gamma.of(self.gamma))
        if self.theta is not None:
            set_(self, "theta", real(self.theta, "theta"))
        set_(self, "direction", plan_sign(self.direction, "direction"))
        set_(self, "d2_point", plan_sign(self.d2_point, "d2_point"))
        set_(self, "unit_input", flag(self.unit_input, "unit_input"))

    def for_state(self, x0) -> Design:
        """This design with theta fixed: (34) at x0 when theta is None, else unchanged."""
        if self.theta is not None:
            return self
        return replace(self, theta=angle34(one_state(x0)))

    def _for_valid_state(self, xs) -> Design:
        """for_state for a state already validated (simulate checks x0 once)."""
        return self if self.theta is not None else replace(self, theta=angle34(xs))

    @property
    def plan(self) -> tuple[int, int]:
        """The plan inputs (direction, d2_point)."""
        return self.direction, self.d2_point


class DesignFields:
    """The fields of ``self.design`` read as attributes (the feedbacks and Trajectory carry a Design)."""

    design: Design

    @property
    def alpha(self) -> float:
        """Aspect ratio of the loop (14) (``design.alpha``)."""
        return self.design.alpha

    @property
    def gamma(self) -> Gamma:
        """Final reference of phi (43), a Gamma (``design.gamma``)."""
        return self.design.gamma

    @property
    def theta(self) -> float:
        """Pre-rotation angle (34) (``design.theta``)."""
        return self.design.theta

    @property
    def direction(self) -> int:
        """Plan input: direction of travel to the far end of D1 (``design.direction``)."""
        return self.design.direction

    @property
    def d2_point(self) -> int:
        """Plan input: point of D2 (``design.d2_point``)."""
        return self.design.d2_point

    @property
    def unit_input(self) -> bool:
        """u = K(x) / ||K(x)|| (``design.unit_input``)."""
        return self.design.unit_input

    @property
    def gamma_index(self) -> int:
        """0 for gamma = 0, 1 for pi."""
        return self.design.gamma.index

    @property
    def gamma_c(self) -> float:
        """Branch centre of phi (44)."""
        return self.design.gamma.center


def fixed_design(owner: str, design, *, alpha, gamma, theta, direction, d2_point) -> Design:
    """The Design a feedback (``owner``: its class name) is built with: ``design`` or the loose
    keywords (theta default 0), with theta fixed; ValueError naming theta or design otherwise."""
    if design is None and theta is None:
        raise ValueError(f"theta: {owner} needs a fixed angle (Design.for_state(x0) gives (34))")
    design = design_from(design, alpha=alpha, gamma=gamma, theta=theta, direction=direction, d2_point=d2_point,
                         theta_default=0.0)
    if design.theta is None:
        raise ValueError("design: theta is None; fix the angle with design.for_state(x0)")
    return design


def design_from(design, *, alpha=1.0, gamma=math.pi, theta=None, direction=0, d2_point=0,
                theta_default=None) -> Design:
    """The Design a call means: ``design`` itself, or one built from the loose keywords.

    The two are exclusive: with ``design`` given, every loose keyword must keep its default
    (alpha 1, gamma pi, theta ``theta_default``, plan (0, 0)); ValueError naming design otherwise.
    """
    if design is None:
        return Design(alpha=alpha, gamma=gamma, theta=theta, direction=direction, d2_point=d2_point)
    if not isinstance(design, Design):
        raise ValueError(f"design: expected a crosschain.Design, got {type(design).__name__}")
    if (alpha, gamma, theta, direction, d2_point) != (1.0, math.pi, theta_default, 0, 0):
        raise ValueError("design: give either design= or alpha, gamma, theta, direction, d2_point, not both")
    return design
