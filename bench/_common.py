"""What every bench section shares: the seeded states, timing, logging, number formatting, figures."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
for _p in (str(ROOT), str(ROOT / "bench")):
    if _p not in sys.path:
        sys.path.insert(0, _p)

SEED = 20240  # the Monte-Carlo suite's seed for box 2 (crosschain.montecarlo SUITE_SEEDS)
BOX = 2.0
GAMMA = math.pi
FIG_DIR = ROOT / "docs" / "figures"  # set by the driver (bench/run.py): --quick writes next to --out


def log(msg: str) -> None:
    print(msg, flush=True)


def timed(fn, *, min_time_s: float = 0.2, max_number: int = 100_000, repeat: int = 5,
          clock=time.perf_counter) -> dict:
    """Seconds per call of fn(): best and median over `repeat` rounds of `number` calls each.

    clock: time.perf_counter (wall) or time.thread_time (CPU time of this thread: what the call
    costs, whatever else runs on the machine).
    """
    fn()  # warm up (caches, lazy compilation)
    t0 = clock()
    fn()
    one = max(clock() - t0, 1e-7)
    number = int(min(max(1, min_time_s / one), max_number))
    rounds = []
    for _ in range(repeat):
        t0 = clock()
        for _ in range(number):
            fn()
        rounds.append((clock() - t0) / number)
    return {"best": min(rounds), "median": float(np.median(rounds)), "number": number, "repeat": repeat}


def stats(v) -> dict:
    a = np.asarray([x for x in v if math.isfinite(x)], dtype=float)
    if a.size == 0:
        return {"n": 0}
    return {"n": int(a.size), "min": float(a.min()), "median": float(np.median(a)), "p90": float(np.quantile(a, 0.9)),
            "max": float(a.max())}


def rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(ROOT))
    except ValueError:
        return str(p)


def pyplot():
    """matplotlib.pyplot on the Agg backend (the figures are files; no display), in crosschain's style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from crosschain.plots import use_style

    use_style()
    return plt


def save_figure(fig, path: Path) -> str:
    """Lay out fig, write it to path at 120 dpi with its labels (crosschain's save) and close it; the
    path relative to the repo."""
    from crosschain._plotting.style import save

    fig.tight_layout()
    save(fig, path, dpi=120)
    pyplot().close(fig)
    return rel(path)


def fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if abs(v) >= 1e5:
        return f"{v:.2e}"
    return f"{v:.{digits}g}"


def target_row(res: dict, label: str, key: str, unit: str, baseline: str = "") -> list[tuple[str, str, str, str]]:
    """One table row for res[key] with its target (from res["targets"], filled by the driver); none if absent."""
    if key not in res:
        return []
    t = res.get("targets", {}).get(key)
    target = f"{t['target']} {'(met)' if t['met'] else '(**missed**)'}" if t else ""
    return [(label, f"{fmt(res[key])} {unit}", target, baseline)]
