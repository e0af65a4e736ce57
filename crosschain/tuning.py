"""Per-state tuning of the switched law's free design choices for the shortest reach time.

The law of Section III-D leaves these choices free: the aspect ratio alpha of the loop
(14), the final reference gamma in {0, pi} of (43), the pre-rotation angle theta ((34) is
one admissible choice; (1) is invariant under every rotation (35)-(39)), the direction of
travel on the loop to the far end of D1, and the point of D2 where z2 is steered (the
law's plan inputs ``direction`` and ``d2_point``; 0 lets the law's own cost decide). Every
choice reaches the origin in finite time, but not in the same time. ``tune`` runs
candidates and keeps the fastest: first every (theta, alpha, gamma) with the first plan (by
default the law's cost), then every other plan for the ``refine`` fastest of those
(``search="grid"``); or a fine search (``search="fine"``): alpha continuous in
FINE_ALPHA_RANGE, theta on a finer grid, every plan on the best, then a local pattern search
in (log alpha, theta). Hybrid candidates run all at once on the closed-form batch engine
(crosschain._sim.batch.run_batch: one state's run is the same to the bit alone or in a batch,
so ``simulate`` reproduces the result exactly); sampled ones one simulation each.

"Fastest" is one of two objectives. ``"time"`` is the reach time itself; but the inputs u
of (27) grow with the loop's size and with alpha, so a larger loop can be faster only by
using larger inputs. ``"normalized"`` is the reach time at equal actuator authority,
``t_final * max ||u||``: (1) is driftless, so running the same path with the inputs
scaled to peak norm 1 takes exactly that long, and the Euclidean norm, like (1), is
rotation invariant, so every theta faces the same bound (crosschain.optimal._mintime.min_time_norm
is the matching physical limit).

``tune(..., unit_input=True)`` searches the unit-input law instead (``Design(unit_input=True)``,
u = K(x) / ||K(x)||): the same paths at ||u|| = 1 throughout, so its reach time is already the
time at equal authority, and the searched designs are compared on that.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np

from crosschain._core.design import Design, check_alpha
from crosschain._core.modes import Gamma
from crosschain._core.validate import as_array, choice, flag, one_state, plan_sign, positive, positive_int, real
from crosschain._law.feedback import SwitchedFeedback, homogeneous_size
from crosschain._model.transform import angle34, prerotation_angle
from crosschain._sim.batch import run_batch
from crosschain._sim.simulate import METHODS, SWITCHING_TOL, simulate

DEFAULT_ALPHAS = (0.5, 1.0, 2.0, 4.0)
DEFAULT_GAMMAS = (0.0, math.pi)
DEFAULT_PLAN_SIGNS = (0, 1, -1)  # 0 first: the law's own cost is the plan of the first stage
DEFAULT_REFINE = 4
OBJECTIVES = ("time", "normalized")
N_THETA = 12
SEARCHES = ("grid", "fine")
FINE_ALPHA_RANGE = (0.25, 4.0)  # alpha of the fine search (geometric grid, then continuous)
FINE_N_ALPHA, FINE_N_THETA = 9, 24  # its grid: 9 alphas, (34) and 24 angles k pi / 12
FINE_PLAN_SEEDS, FINE_REFINE_SEEDS, FINE_REFINE_ROUNDS = 6, 3, 10
# two reach times closer than this (relative) are a tie, broken by the candidate order
TIE_RTOL = 1e-12


@dataclass(frozen=True)
class TunedChoice:
    """The fastest design choice found for one initial state.

    Attributes
    ----------
    alpha : float
        Aspect ratio of the loop (14).
    gamma : float
        Final reference of phi, 0 or pi (43).
    theta : float
        Pre-rotation angle; pass it to ``crosschain.simulate(..., theta=theta)``.
    direction, d2_point : int
        Plan inputs of the law in {-1, 0, 1} (0: the law's cost chooses).
    t_final : float
        Reach time of the hybrid (or sampled) simulation with this choice.
    objective : {"time", "normalized"}
        What was minimised: ``score`` is t_final, or t_final * u_peak.
    x0 : tuple of float
        The initial state the choice was tuned for.
    unit_input : bool
        The law searched: the paper's (False) or the unit-input law u = K(x) / ||K(x)||
        (``Design.unit_input``; its u_peak is 1, so both objectives are its reach time).
    u_peak : float
        max ||u|| along the chosen trajectory: the exact peak of the closed forms for hybrid
        candidates, the dense output's for sampled ones (nan for a sampled run tuned for time,
        which records no dense output).
    n_evaluated : int
        Number of candidates simulated.
    n_reached : int
        Number of candidates that reached the origin within t_max.
    t_default : float
        Objective (``score``) of the default choice (alpha = 1, gamma = pi, theta of (34),
        the law's own plan), nan when it is not among the candidates or did not reach the
        origin: ``t_default / score`` is what the tuning bought.
    t_first_plan : float
        Least objective of the first stage (every theta, alpha, gamma with the first plan,
        by default the law's own): ``t_first_plan / score`` is what the plan search bought.
    """

    alpha: float
    gamma: float
    theta: float
    t_final: float
    direction: int = 0
    d2_point: int = 0
    n_evaluated: int = 0
    n_reached: int = 0
    t_default: float = math.nan
    t_first_plan: float = math.nan
    objective: str = "time"
    u_peak: float = math.nan
    x0: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)
    unit_input: bool = False

    @property
    def design(self) -> Design:
        """The chosen design: ``crosschain.simulate(x0, design=c.design)`` reproduces ``t_final``."""
        return Design(alpha=self.alpha, gamma=self.gamma, theta=self.theta, direction=self.direction,
                      d2_point=self.d2_point, unit_input=self.unit_input)

    def feedback(self) -> SwitchedFeedback:
        """The static feedback u = K(x) with this design and the tolerances simulate uses for x0."""
        return SwitchedFeedback.for_initial_state(self.x0, design=self.design)

    @property
    def score(self) -> float:
        """The minimised objective: t_final, or t_final * u_peak for "normalized"."""
        return self.t_final * self.u_peak if self.objective == "normalized" else self.t_final


def default_thetas(x0) -> tuple[float, ...]:
    """The angle of (34) for x0, then N_THETA equally spaced angles k 2 pi / N_THETA in (-pi, pi]."""
    xs, _ = as_array(x0, "x0", 5)
    grid = [math.remainder(2.0 * math.pi * k / N_THETA, 2.0 * math.pi) for k in range(N_THETA)]
    return (prerotation_angle(xs), *grid)


def _floats(values, name: str, check) -> tuple:
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        values = (values,)
    out = tuple(check(v, name) for v in values)
    if not out:
        raise ValueError(f"{name}: must contain at least one value")
    return out


@dataclass(frozen=True)
class Candidate:
    """One design the search tries: the plan (direction, d2_point), theta, alpha and gamma."""

    direction: int
    d2_point: int
    theta: float
    alpha: float
    gamma: Gamma

    @property
    def design(self) -> Design:
        return Design(alpha=self.alpha, gamma=self.gamma, theta=self.theta, direction=self.direction,
                      d2_point=self.d2_point)


@dataclass(frozen=True)
class Score:
    """What a candidate achieved: the objective, the reach time and max ||u|| (all nan: it failed)."""

    objective: float
    t_final: float
    u_peak: float

    @property
    def ok(self) -> bool:
        return math.isfinite(self.objective)


FAILED = Score(math.nan, math.nan, math.nan)


def _run_hybrid(xs: np.ndarray, cands: list[Candidate], t_max: float, normalized: bool,
                unit_input: bool = False) -> list[Score]:
    """The score of every candidate, all at once on the batch engine."""
    if not cands:
        return []
    n = len(cands)
    B = run_batch(np.broadcast_to(xs, (n, 5)), alpha=[c.alpha for c in cands],
                  gamma_index=[c.gamma.index for c in cands], theta=[c.theta for c in cands],
                  direction=[c.direction for c in cands], d2_point=[c.d2_point for c in cands], tol=SWITCHING_TOL,
                  scale=1.0 + homogeneous_size(xs), t_max=t_max, unit_input=unit_input)
    out = []
    for i in range(n):
        if not B.reached[i] or B.error[i] or not math.isfinite(B.t_final[i]):
            out.append(FAILED)
            continue
        t, up = float(B.t_final[i]), float(B.u_peak[i])
        out.append(Score(t * up if normalized else t, t, up))
    return out


def _run_simulate(xs, cands: list[Candidate], method: str, dt: float, t_max: float, normalized: bool) -> list[Score]:
    """The same, one simulation a candidate (the sampled simulator)."""
    out = []
    for c in cands:
        try:
            tr = simulate(xs, design=c.design, method=method, dt=dt, t_max=t_max, dense=normalized)
        except RuntimeError:  # a phase without finite duration: this choice fails here
            out.append(FAILED)
            continue
        if not (tr.reached and math.isfinite(tr.t_final)):
            out.append(FAILED)
            continue
        t = float(tr.t_final)
        up = tr.u_peak if normalized else math.nan
        out.append(Score(t * up if normalized else t, t, up))
    return out


def _best(scores: list[Score]) -> int | None:
    """Index of the least objective; a tie (relative difference <= TIE_RTOL) goes to the earlier candidate."""
    best = None
    for i, r in enumerate(scores):
        if r.ok and (best is None or r.objective < scores[best].objective * (1.0 - TIE_RTOL)):
            best = i
    return best


def _ranked(scores: list[Score]) -> list[int]:
    """Indices of the successful candidates, best first (stable: ties keep the candidate order)."""
    return [i for i in np.argsort([r.objective if r.ok else math.inf for r in scores], kind="stable")
            if scores[i].ok]


def _choice(xs, cands: list[Candidate], results: list[Score], n_first: int, t_default: float, t_max: float,
            objective: str, unit_input: bool) -> TunedChoice:
    """The TunedChoice of the best candidate; RuntimeError when none reached the origin."""
    best = _best(results)
    if best is None:
        raise RuntimeError(f"tune: none of the {len(cands)} candidates reached the origin within t_max = {t_max}")
    c, r = cands[best], results[best]
    t_first = min((s.objective for s in results[:n_first] if s.ok), default=math.nan)
    return TunedChoice(alpha=float(c.alpha), gamma=c.gamma, theta=float(c.theta), t_final=r.t_final,
                       direction=c.direction, d2_point=c.d2_point, n_evaluated=len(cands),
                       n_reached=sum(s.ok for s in results), t_default=t_default, t_first_plan=t_first,
                       objective=objective, u_peak=r.u_peak,
                       x0=tuple(float(v) for v in xs), unit_input=unit_input)


def tune(x0, alphas=DEFAULT_ALPHAS, gammas=DEFAULT_GAMMAS, thetas=None, method: str = "hybrid", *,
         directions=DEFAULT_PLAN_SIGNS, d2_points=DEFAULT_PLAN_SIGNS, refine: int | None = DEFAULT_REFINE,
         dt: float = 1e-3, t_max: float = 100.0, objective: str = "time", search: str = "grid",
         unit_input: bool = False) -> TunedChoice:
    """Search alpha, gamma, theta, the direction of travel and the point of D2 for the
    shortest reach time from x0 (raw, or at peak input norm 1).

    Parameters
    ----------
    x0 : array_like, shape (5,)
        Initial state of (1).
    alphas : sequence of float
        Candidate aspect ratios (in crosschain.ALPHA_RANGE); search "grid" only.
    gammas : sequence of {0, pi}
        Candidate final references.
    thetas : sequence of float, optional
        Candidate pre-rotation angles; default: the angle of (34), then 12 angles
        k pi / 6 (``default_thetas``); search "grid" only.
    method : {"hybrid", "sampled"}
        Simulator of each candidate (hybrid: all candidates at once on the closed-form batch
        engine; sampled: one simulation each, ~10,000 times slower).
    directions : sequence of {0, 1, -1}
        Candidate directions of travel to the far end of D1 (``SwitchedFeedback``).
    d2_points : sequence of {0, 1, -1}
        Candidate points of D2 for the z2 phase.
    refine : int or None
        The plans (direction, d2_point) other than the first are tried for the ``refine``
        fastest (theta, alpha, gamma) of the first stage only (>= 1); None tries every
        plan with every (theta, alpha, gamma); search "grid" only.
    dt : float
        Sampling period of the sampled method, and (sampled only) the output resolution at
        which the peak input norm is measured for objective "normalized" (> 0). Hybrid
        candidates use the exact peak of the closed forms (never below the dense output's,
        within O(dt^2) of it).
    t_max : float
        Time limit of each simulation (> 0); a candidate that does not reach the origin by
        then is discarded.
    objective : {"time", "normalized"}
        Minimise the reach time t_final, or t_final * max ||u|| (the reach time with the
        inputs scaled to peak norm 1; see the module docstring).
    search : {"grid", "fine"}
        "grid": the candidates above (136 by default). "fine" (hybrid only): alpha in
        FINE_ALPHA_RANGE on a geometric grid of FINE_N_ALPHA, theta at (34) and FINE_N_THETA
        angles, both gammas given; every other plan on the FINE_PLAN_SEEDS best; then
        FINE_REFINE_ROUNDS rounds of a pattern search in (log alpha, theta) from the
        FINE_REFINE_SEEDS best (8 neighbours each, the step halved when none is better),
        plan and gamma fixed: 739 candidates by default.
    unit_input : bool
        Search the unit-input law (every candidate a ``Design(unit_input=True)``: u = K(x) /
        ||K(x)||, the same paths at ||u|| = 1; hybrid only). Its reach time is already at
        ||u|| = 1, so "normalized" and "time" rank its candidates alike.

    Returns
    -------
    TunedChoice
        The candidate with the least objective. Ties (relative difference <= 1e-12) go to
        the earliest candidate in the order plans (outer: directions, then d2_points),
        thetas, alphas, gammas (inner), so the result is deterministic; with the defaults
        the first candidate is the law's own plan, the default theta of (34) and the
        smallest alpha.

    Raises
    ------
    ValueError
        On bad input.
    RuntimeError
        When no candidate reaches the origin within t_max.

    Notes
    -----
    ``crosschain.simulate(x0, design=c.design, method=method, dt=dt)`` reproduces
    ``c.t_final`` exactly (the same computation).
    """
    xs = one_state(x0)
    search = choice(search, "search", SEARCHES)
    g_list = tuple(Gamma.of(g) for g in _floats(gammas, "gammas", lambda v, n: v))
    plans = [(dr, d2) for dr in _signs(directions, "directions") for d2 in _signs(d2_points, "d2_points")]
    method = choice(method, "method", METHODS)
    dt = positive(dt, "dt")
    t_max = positive(t_max, "t_max")
    objective = choice(objective, "objective", OBJECTIVES)
    unit_input = flag(unit_input, "unit_input")
    if unit_input and method != "hybrid":
        raise ValueError("unit_input: the unit-input law is tuned on the hybrid engine only; use method='hybrid' "
                         "(DigitalController(dt, design=result.design) then runs it sampled)")
    if search == "fine":
        if method != "hybrid":
            raise ValueError("search: 'fine' runs on the hybrid batch engine; use method='hybrid'")
        if alphas is not DEFAULT_ALPHAS or thetas is not None or refine != DEFAULT_REFINE:
            raise ValueError("search: 'fine' chooses alpha and theta itself; alphas, thetas and refine are for "
                             "search='grid'")
        return _fine(xs, g_list, plans, t_max, objective, unit_input)
    if refine is not None:
        refine = positive_int(refine, "refine")
    return _grid(xs, plans, default_thetas(xs) if thetas is None else _floats(thetas, "thetas", real),
                 _floats(alphas, "alphas", check_alpha), g_list, refine, method, dt, t_max, objective, unit_input)


def _grid(xs, plans: list, th_list, a_list, g_list, refine: int | None, method: str, dt: float, t_max: float,
          objective: str, unit_input: bool) -> TunedChoice:
    """The grid search of ``tune(search="grid")`` (see there); inputs validated."""
    normalized = objective == "normalized"
    grid = [(th, a, g) for th in th_list for a in a_list for g in g_list]

    def run(cands: list[Candidate]) -> list[Score]:
        if method == "hybrid":
            return _run_hybrid(xs, cands, t_max, normalized, unit_input)
        return _run_simulate(xs, cands, method, dt, t_max, normalized)

    first_c = [Candidate(*plans[0], *c) for c in grid]
    first = run(first_c)
    cands, results = list(first_c), list(first)
    if len(plans) > 1:
        ranked = sorted((r.objective, i) for i, r in enumerate(first) if r.ok)
        # the refine fastest, in candidate order (not rank order), so that ties keep that order
        keep = grid if refine is None else [grid[i] for i in sorted(i for _, i in ranked[:refine])]
        more = [Candidate(*p, *c) for p in plans[1:] for c in keep]
        cands += more
        results += run(more)
    default = Candidate(0, 0, angle34(xs), 1.0, Gamma.PI)
    t_default = next((r.objective for c, r in zip(cands, results, strict=True) if c == default and r.ok), math.nan)
    return _choice(xs, cands, results, len(first_c), t_default, t_max, objective, unit_input)


def _fine(xs: np.ndarray, g_list: tuple, plans: list, t_max: float, objective: str,
          unit_input: bool = False) -> TunedChoice:
    """The fine search of ``tune(search="fine")`` (see there); inputs validated."""
    normalized = objective == "normalized"
    lo, hi = FINE_ALPHA_RANGE
    alphas = np.geomspace(lo, hi, FINE_N_ALPHA)
    th34 = angle34(xs)
    thetas = [th34, *(math.remainder(2 * math.pi * k / FINE_N_THETA, 2 * math.pi) for k in range(FINE_N_THETA))]
    cands = [Candidate(*plans[0], th34, 1.0, Gamma.PI)]  # the default design first (t_default)
    cands += [Candidate(*plans[0], th, float(a), g) for th in thetas for a in alphas for g in g_list]
    results = _run_hybrid(xs, cands, t_max, normalized, unit_input)
    t_default = results[0].objective
    n_first = len(cands)
    # every other plan on the best designs of the grid
    seeds = [cands[i] for i in _ranked(results)[:FINE_PLAN_SEEDS]]
    more = [replace(c, direction=p[0], d2_point=p[1]) for c in seeds for p in plans[1:]]
    cands += more
    results += _run_hybrid(xs, more, t_max, normalized, unit_input)
    # pattern search in (log alpha, theta) from the best few, plan and gamma fixed
    step = (math.log(alphas[1] / alphas[0]), 2 * math.pi / FINE_N_THETA)
    pts = [[cands[i], results[i].objective, *step] for i in _ranked(results)[:FINE_REFINE_SEEDS]]
    for _ in range(FINE_REFINE_ROUNDS):
        rnd = [replace(c, theta=math.remainder(c.theta + dth * st, 2 * math.pi),
                       alpha=math.exp(min(max(math.log(c.alpha) + da * sa, math.log(lo)), math.log(hi))))
               for c, _s, sa, st in pts for da, dth in _MOVES]
        res = _run_hybrid(xs, rnd, t_max, normalized, unit_input)
        cands += rnd
        results += res
        for k, p in enumerate(pts):
            mine = res[8 * k:8 * k + 8]
            j = min(range(8), key=lambda j: mine[j].objective if mine[j].ok else math.inf)
            if mine[j].ok and mine[j].objective < p[1] * (1.0 - TIE_RTOL):
                p[0], p[1] = rnd[8 * k + j], mine[j].objective
            else:
                p[2], p[3] = p[2] / 2, p[3] / 2
    return _choice(xs, cands, results, n_first, t_default, t_max, objective, unit_input)


_MOVES = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))  # the pattern search's 8 neighbours


def _signs(values, name: str) -> tuple[int, ...]:
    return tuple(dict.fromkeys(_floats(values, name, plan_sign)))  # repeated plans are tried once


__all__ = ["DEFAULT_ALPHAS", "DEFAULT_GAMMAS", "DEFAULT_PLAN_SIGNS", "DEFAULT_REFINE", "FINE_ALPHA_RANGE", "N_THETA",
           "OBJECTIVES", "SEARCHES", "TunedChoice", "default_thetas", "tune"]
