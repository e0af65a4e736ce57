"""Warm starts for the shortest plans of (1): a table of shortest plans from states of size 1.

(1) is homogeneous (a plan from delta_c x is delta_c of the plan from x, its sides times c) and
invariant under the rotation (35)-(39) of (x1, x2) and (x4, x5) together, and under the reflection
(x1, x2, x3, x4, x5) -> (x1, -x2, -x3, -x4, x5) with u2 -> -u2 (both checked on (1) in the tests).
So the shortest plans from all states are those from a 3-dimensional set of states of size 1, up to
a rotation and a reflection. The table (crosschain/systems/_data/shortest16.npy, written by
tools/shortest_table.py: IPOPT from the law's paths under several designs, then each entry
re-solved from its neighbours' plans, the shortest kept) holds the sides of such plans and their
multipliers; the start of each plan is recomputed from its sides by the exact backward flow of
(1). A query at a state of size 1 takes the entries nearest in rotation-invariant features, each
rotated (and reflected) onto the state: a warm start a few SQP iterations from a shortest plan.
"""

from __future__ import annotations

import importlib.resources
import threading
from dataclasses import dataclass

import numpy as np

from crosschain._generated import scalar_kernels as S
from crosschain._law.feedback import homogeneous_size

WEIGHTS = np.array([1.0, 1.0, 2.0, 3.0, 3.0])  # of (1) and of the privileged coordinates
REFLECT_STATE = np.array([1.0, -1.0, -1.0, -1.0, 1.0])  # x -> (x1, -x2, -x3, -x4, x5); multipliers alike
REFLECT_SIDE = np.array([1.0, -1.0])  # u -> (u1, -u2)
TABLE_FILE = "shortest16.npy"


def rotate_state(x: np.ndarray, angle: float) -> np.ndarray:
    """The rotation (35)-(39) by ``angle`` applied to a state of (1) (or to the multipliers of its end state)."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.array(x, dtype=float)
    out[0], out[1] = c * x[0] - s * x[1], s * x[0] + c * x[1]
    out[3], out[4] = c * x[3] - s * x[4], s * x[3] + c * x[4]
    return out


def rotate_sides(d: np.ndarray, angle: float) -> np.ndarray:
    """The same rotation applied to the sides (2N,) of a plan."""
    c, s = np.cos(angle), np.sin(angle)
    sides = np.asarray(d, dtype=float).reshape(-1, 2)
    return np.column_stack([c * sides[:, 0] - s * sides[:, 1], s * sides[:, 0] + c * sides[:, 1]]).ravel()


def start_of(d: np.ndarray) -> np.ndarray:
    """The state of (1) from which the sides d (2N,) end on the origin: the backward flow, exact.

    A constant input's flow is x + t f(x, u) for every t (Df f = 0), so piece k is undone by
    x -> x + f(x, -d_k).
    """
    x = [0.0] * 5
    for a, b in np.asarray(d, dtype=float).reshape(-1, 2)[::-1]:
        v = S.crosschain_f(x, [-a, -b])
        x = [xi + vi for xi, vi in zip(x, v, strict=True)]
    return np.array(x)


def features(X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation-invariant features of states of size 1 and the two complex numbers that rotate.

    z = x1 + i x2 (weight 1) and w = (x4 + i x5) / |x4 + i x5|^(2/3) (weight 1 too) both turn by the
    rotation's angle; |z|, |w|, sgn(x3) |x3|^(1/2) and conj(z) w do not.
    """
    X = np.atleast_2d(X)
    z = X[:, 0] + 1j * X[:, 1]
    w = X[:, 3] + 1j * X[:, 4]
    w = w / np.maximum(np.abs(w), 1e-300) ** (2.0 / 3.0)
    c = np.conj(z) * w
    t = np.sign(X[:, 2]) * np.sqrt(np.abs(X[:, 2]))
    return np.column_stack([np.abs(z), np.abs(w), t, c.real, c.imag]), z, w


@dataclass(frozen=True)
class Table:
    """Shortest plans from states of size 1: starts X (M, 5), sides D (M, 2N), multipliers L (M, 5)."""

    X: np.ndarray
    D: np.ndarray
    L: np.ndarray

    def __post_init__(self) -> None:
        feats, z, w = features(self.X)
        object.__setattr__(self, "_feats", feats)
        object.__setattr__(self, "_z", z)
        object.__setattr__(self, "_w", w)

    @classmethod
    def from_sides(cls, D: np.ndarray, L: np.ndarray) -> Table:
        """Entries from their sides and multipliers: starts recomputed, every entry dilated to size 1."""
        D = np.asarray(D, dtype=float)
        L = np.asarray(L, dtype=float)
        X = np.array([start_of(d) for d in D])
        sizes = np.array([homogeneous_size(x) for x in X])
        # delta_c: x_j -> c^w_j x_j, sides -> c sides, so J_j -> c^(w_j - 1) J_j and d + J^T lam = 0
        # holds with lam_j -> c^(2 - w_j) lam_j
        c = 1.0 / sizes
        return cls(X * c[:, None] ** WEIGHTS, D * c[:, None], L * c[:, None] ** (2.0 - WEIGHTS))

    def seeds(self, unit: np.ndarray, k: int = 3) -> list[tuple[np.ndarray, np.ndarray]]:
        """The k warm starts (sides, multipliers) nearest to the state ``unit`` (of size 1), nearest first.

        Each entry is rotated by the angle that best aligns its z and w with the state's (least
        squares), after reflecting the state when the reflected state is nearer.
        """
        found = []
        for reflect in (False, True):
            q = unit * REFLECT_STATE if reflect else unit
            fq, zq, wq = features(q)
            dist = np.linalg.norm(self._feats - fq, axis=1)
            near = np.argpartition(dist, k)[:k] if k < len(dist) else np.arange(len(dist))
            for e in near[np.argsort(dist[near])]:
                found.append((float(dist[e]), reflect, int(e), zq[0], wq[0]))
        found.sort(key=lambda f: f[0])
        out = []
        for _, reflect, e, zq, wq in found[:k]:
            angle = float(np.angle(np.conj(self._z[e]) * zq + np.conj(self._w[e]) * wq))
            d, lam = rotate_sides(self.D[e], angle), rotate_state(self.L[e], angle)
            if reflect:
                d, lam = (d.reshape(-1, 2) * REFLECT_SIDE).ravel(), lam * REFLECT_STATE
            out.append((d, lam))
        return out


_LOCK = threading.Lock()
_TABLE: list[Table] = []


def table() -> Table:
    """The packaged table (loaded once)."""
    with _LOCK:
        if not _TABLE:
            ref = importlib.resources.files("crosschain.systems._data").joinpath(TABLE_FILE)
            with ref.open("rb") as fh:
                raw = np.load(fh)
            n = raw.shape[1] - 5
            _TABLE.append(Table.from_sides(raw[:, :n], raw[:, n:]))
        return _TABLE[0]


__all__ = ["REFLECT_SIDE", "REFLECT_STATE", "TABLE_FILE", "Table", "features", "rotate_sides", "rotate_state",
           "start_of", "table"]
