"""Shared fixtures and references of the test suite (one conftest for the whole suite).

Test modules import the references with ``from conftest import ...`` (pytest puts tests/ on
sys.path for its rootless conftest, so this is the module pytest itself loaded).
"""

from __future__ import annotations

import math
from functools import cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent  # the repository
GENERATED = ROOT / "generated"

# gamma (43) by its key in derive/ ("0", "pi"): the value, the suffix of the generated
# functions, and the centre gamma_c of phi's branch (gamma_c - pi, gamma_c + pi] (44)
GAMMA = {"0": 0.0, "pi": math.pi}
GKEYS = {"0": "g0", "pi": "gpi"}
GAMMA_C = {"0": 0.0, "pi": -math.pi}

# the events of the run from (51) in the order Section IV reports them: "gets to D1", "z1 reaches 0",
# "passing through D2", "z2 reaches 0", "reaches gamma", "r = 0 is achieved", "terminating"
PAPER_ORDER = ["far end of D1 reached", "z1 = 0", "D2 reached", "z2 = 0", "phi = gamma (sigma2)",
               "r = 0 (sigma1)", "origin reached"]



@cache
def derived() -> dict[str, tuple]:
    """derive/'s figure-8 map (13)-(17), its inverse and the mu-dynamics (26), per gamma key.

    Recomputed from derive/ (never read from generated/) once a test process, about 18 s of SymPy:
    the modules that compare against the derivation share it rather than each paying for it.
    """
    from derive.dynamics import mu_dynamics
    from derive.transform import figure8, inverse

    out = {}
    for g in GAMMA:
        fig = figure8(g)
        out[g] = (fig, inverse(fig), mu_dynamics(fig))
    return out


def switching_set_xi(rng: np.random.Generator, gamma_c: float, *, per_psi: int, per_r0: int) -> np.ndarray:
    """xi = (r, d, phi, z1, z2) on the switching sets of Section III-D, for branch centre gamma_c (44).

    psi = phi - gamma_c in {0, +-pi/2, +-pi} or random, each with z free, z1 = 0, z2 = 0 or z = 0
    (per_psi states each); then r = 0 (the set D and sigma1) with z free, z = 0 or d = 0 (per_r0 each).
    """
    rows = []
    for psi in (0.0, math.pi / 2, -math.pi / 2, math.pi, -math.pi, None):
        for zmode in ("free", "z1=0", "z2=0", "z=0"):
            for _ in range(per_psi):
                z1, z2 = rng.uniform(-2, 2, 2)
                z1 = 0.0 if zmode in ("z1=0", "z=0") else z1
                z2 = 0.0 if zmode in ("z2=0", "z=0") else z2
                p = rng.uniform(-math.pi, math.pi) if psi is None else psi
                rows.append([rng.uniform(0.1, 2.0), rng.uniform(-1.5, 1.5), gamma_c + p, z1, z2])
    for zmode in ("free", "z=0", "d=0"):
        for _ in range(per_r0):
            z1, z2 = (0.0, 0.0) if zmode != "free" else tuple(rng.uniform(-2, 2, 2))
            rows.append([0.0, 0.0 if zmode == "d=0" else rng.uniform(-1.5, 1.5), gamma_c, z1, z2])
    return np.array(rows)


def c_example_runs(rng: np.random.Generator) -> list[tuple[tuple, tuple | None]]:
    """(x, parameters) for the standalone C examples: the paper's x(0) of (51) with the default
    parameters (None), then 6 states of [-2, 2]^5, each with (alpha, theta, tol, direction, d2_point)."""
    runs: list[tuple[tuple, tuple | None]] = [((-1.5, -0.1, -2.55, -1.58, 3.12), None)]
    for x in rng.uniform(-2.0, 2.0, (6, 5)):
        runs.append((tuple(x), (float(rng.uniform(0.5, 2.0)), float(rng.uniform(-3, 3)), 1e-9,
                                int(rng.integers(-1, 2)), int(rng.integers(-1, 2)))))
    return runs
