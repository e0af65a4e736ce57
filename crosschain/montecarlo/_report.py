"""Results of the Monte-Carlo runs: one run, the report of many, and their text."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from crosschain._core.design import Design
from crosschain._core.modes import Gamma
from crosschain.montecarlo._criteria import ABS_TOL, REL_TOL, final_tolerance


def _fmt(v: float) -> str:
    """Full-precision text of a float that float() reads back exactly."""
    return repr(float(v))


def rerun_command(x0, alpha: float, gamma: float, method: str, t_max: float, dt: float,
                  direction: int = 0, d2_point: int = 0, unit_input: bool = False) -> str:
    """The ``crosschain simulate`` command line that reproduces one run, judged by the same tolerance."""
    g = str(Gamma.of(gamma))
    cmd = (f"crosschain simulate --x0 {','.join(_fmt(v) for v in np.asarray(x0, dtype=float))} "
           f"--alpha {_fmt(alpha)} --gamma {g} --method {method} --t-max {_fmt(t_max)}")
    tol = final_tolerance(x0)
    if tol > 0:  # 0 only at the origin, which the CLI's default tolerance judges the same
        cmd += f" --tol {_fmt(tol)}"
    if method == "sampled":
        cmd += f" --dt {_fmt(dt)}"
    if direction or d2_point:
        cmd += f" --direction={direction} --d2-point={d2_point}"
    if unit_input:
        cmd += " --unit-input"
    return cmd


@dataclass
class RunResult:
    """Outcome of one closed-loop run (what the Monte-Carlo and the special states record).

    Attributes
    ----------
    x0 : list of float
        Initial state.
    ok : bool
        The run meets the success criterion.
    reached : bool
        The simulator reported the origin within t_max.
    t_final : float
        Reach time (nan when not reached).
    n_switches : int
        Number of mode changes (-1 when the run raised).
    final_error : float
        max_i |x_final_i| (nan when the run raised).
    reason : str
        Why the run failed ("" when ok).
    last_event : str
        The last mode change of the run ("" if none).
    """

    x0: list[float]
    ok: bool
    reached: bool
    t_final: float
    n_switches: int
    final_error: float
    reason: str = ""
    last_event: str = ""


@dataclass
class MonteCarloReport:
    """Summary of a Monte-Carlo run.

    Attributes
    ----------
    n, seed, box, alpha, gamma, method
        The configuration (states uniform in [-box, box]^5 from default_rng(seed)).
    direction, d2_point : int
        The law's plan inputs (0: the law's own cost), see ``crosschain.SwitchedFeedback``.
    success_rate : float
        Fraction of the n runs that meet the success criterion.
    reach_time : dict
        ``min``, ``median``, ``p95``, ``max`` of the reach time over the successful runs (nan if none).
    max_switches : int
        Largest number of mode changes over all runs that did not raise.
    max_final_error : float
        Largest max_i |x_final_i| over the successful runs.
    failures : list of dict
        One entry per failed run: ``x0`` (list of float), ``reason`` and ``rerun``
        (a ``crosschain simulate`` command line with full-precision floats).
    elapsed_s : float
        Wall time of the run (the only field that is not reproducible).
    t_max, dt : float
        Time limit and sampling period used.
    unit_input : bool
        The runs used the unit-input law u = K(x) / ||K(x)|| (``Design.unit_input``): the same
        paths and successes as the paper's law, reach times at ||u|| = 1.
    """

    n: int
    seed: int
    box: float
    alpha: float
    gamma: float
    method: str
    success_rate: float
    reach_time: dict[str, float]
    max_switches: int
    max_final_error: float
    failures: list[dict] = field(default_factory=list)
    elapsed_s: float = 0.0
    t_max: float = math.nan
    dt: float = 1e-3
    direction: int = 0
    d2_point: int = 0
    unit_input: bool = False

    @property
    def design(self) -> Design:
        """The design every run used (theta None: each state's own angle (34))."""
        return Design(alpha=self.alpha, gamma=self.gamma, direction=self.direction, d2_point=self.d2_point,
                      unit_input=self.unit_input)

    def to_dict(self) -> dict:
        """A JSON-ready dict (nan becomes None)."""

        def clean(v):
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, dict):
                return {k: clean(w) for k, w in v.items()}
            if isinstance(v, list):
                return [clean(w) for w in v]
            return v

        return clean(asdict(self))


def summarize(results: list[RunResult], *, n: int, seed: int, box: float, alpha: float, gamma: float,
              method: str, t_max: float, dt: float, elapsed_s: float, direction: int = 0,
              d2_point: int = 0, unit_input: bool = False) -> MonteCarloReport:
    """Build the report from the per-state results (in the order the states were drawn)."""
    ok = [r for r in results if r.ok]
    times = np.array([r.t_final for r in ok], dtype=float)
    if times.size:
        rt = {"min": float(times.min()), "median": float(np.median(times)),
              "p95": float(np.percentile(times, 95)), "max": float(times.max())}
    else:
        rt = dict.fromkeys(("min", "median", "p95", "max"), math.nan)
    ran = [r.n_switches for r in results if r.n_switches >= 0]
    failures = [{"x0": r.x0, "reason": r.reason, "last_event": r.last_event,
                 "rerun": rerun_command(r.x0, alpha, gamma, method, t_max, dt, direction, d2_point, unit_input)}
                for r in results if not r.ok]
    return MonteCarloReport(
        n=n, seed=seed, box=box, alpha=alpha, gamma=gamma, method=method,
        success_rate=len(ok) / n, reach_time=rt, max_switches=max(ran) if ran else -1,
        max_final_error=max((r.final_error for r in ok), default=math.nan),
        failures=failures, elapsed_s=elapsed_s, t_max=t_max, dt=dt, direction=direction, d2_point=d2_point,
        unit_input=unit_input)


def report_text(report: MonteCarloReport) -> str:
    """A readable summary of one report."""
    if not isinstance(report, MonteCarloReport):
        raise ValueError(f"report: expected a MonteCarloReport, got {type(report).__name__}")
    r = report
    rt = r.reach_time
    n_ok = round(r.success_rate * r.n)
    lines = [
        f"Monte-Carlo ({r.method}): {r.n} states in [-{r.box:g}, {r.box:g}]^5, seed {r.seed}, "
        f"alpha = {r.alpha:g}, gamma = {'pi' if r.gamma else '0'}, t_max = {r.t_max:g}"
        + (f", plan (direction, d2_point) = ({r.direction:+d}, {r.d2_point:+d})" if r.direction or r.d2_point
           else "") + (", unit-input law u = K/||K||" if r.unit_input else ""),
        f"  reached the origin: {n_ok}/{r.n} ({100 * r.success_rate:.2f} %), each within its final_tolerance(x0): "
        f"max|x_final_i| <= min({ABS_TOL:g} max(1, s)^3, {REL_TOL:g} s), s = max|x0_i|",
        f"  reach time [s]: min {rt['min']:.3f}, median {rt['median']:.3f}, p95 {rt['p95']:.3f}, "
        f"max {rt['max']:.3f}",
        f"  mode changes: at most {r.max_switches}; largest final max|x_i|: {r.max_final_error:.3g}",
        f"  wall time: {r.elapsed_s:.1f} s",
    ]
    if r.failures:
        lines.append(f"  failures ({len(r.failures)}):")
        for fl in r.failures[:10]:
            lines.append(f"    {fl['reason']}")
            lines.append(f"      rerun: {fl['rerun']}")
        if len(r.failures) > 10:
            lines.append(f"    ... and {len(r.failures) - 10} more (see to_dict())")
    return "\n".join(lines)


__all__ = ["MonteCarloReport", "RunResult", "report_text", "rerun_command", "summarize"]
