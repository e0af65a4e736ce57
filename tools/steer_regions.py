"""The regions of the steering sweeps (tools/steer_sweep.py) and the independent replay models.

A set is a system, its parameters and a region of its regular set from which a pair (q0, q_target)
is drawn; the replay model is the system's two fields written here from their published form (the
issue's formulas, the sphere's quaternion kinematics), sharing no code with crosschain.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import crosschain.systems as cs


def _builtin(name: str, fallback: str, **params):
    """The built-in system, or the tests' stand-in until crosschain.systems holds it."""
    cls = getattr(cs, name, None)
    if cls is not None:
        return cls(**params)
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    import steer_stand_ins

    return getattr(steer_stand_ins, fallback)(**params)


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


# --- independent replay models -------------------------------------------------------------------


def _quat_mul(a, b):
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


def _sphere_fields(p):
    rho = p["radius"]

    def fields(q):
        out = np.zeros((6, 2))
        for i, w in enumerate(([0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])):  # omega of u = e1, e2: (-u2, u1, 0) / rho
            out[i, i] = 1.0
            out[2:, i] = 0.5 * _quat_mul(np.concatenate([[0.0], np.array(w) / rho]), q[2:])
        return out

    return fields


def _sphere_distance(q, qt, p):
    e = _quat_mul(q[2:] / np.linalg.norm(q[2:]), qt[2:] * np.array([1, -1, -1, -1]))
    angle = 2 * math.atan2(np.linalg.norm(e[1:]), abs(e[0]))
    return max(math.hypot(q[0] - qt[0], q[1] - qt[1]) / p["radius"], angle)


def _monge_fields(_p):
    return lambda q: np.array([[1, 0], [q[2], 0], [q[3], 0], [0, 1], [q[3] ** 2 / 2 + q[3] ** 3 / 6, 0]], dtype=float)


def _snake_fields(p):
    h0, h1, h2 = p["h0"], p["h1"], p["h2"]

    def fields(q):
        th, q1, q2 = q[2], q[3], q[4]
        D = h0 * math.sin(q2) - h1 * math.sin(q1 - q2) - h2 * math.sin(q1)
        a, b = h0 * (h1 * math.cos(q1 - q2) + h2 * math.cos(q1)), h2 * (h0 * math.cos(q1) + h1)
        return np.array([[-a * math.cos(th) / D, -b * math.cos(th) / D], [-a * math.sin(th) / D, -b * math.sin(th) / D],
                         [(h1 * math.sin(q1 - q2) + h2 * math.sin(q1)) / D, h2 * math.sin(q1) / D], [1, 0], [0, 1]])

    return fields


def _trailer_fields(p):
    d0, l1, d1, l2 = p["d0"], p["l1"], p["d1"], p["l2"]

    def fields(q):
        phi, t1, t2 = q[2], q[3], q[4]
        c1, c12 = math.cos(phi - t1), math.cos(t1 - t2)
        return np.array([[math.cos(phi), 0], [math.sin(phi), 0], [0, 1],
                         [math.sin(phi - t1) / l1, -d0 * c1 / l1],
                         [math.sin(phi - t2) / l2 - (d1 + l1) * math.sin(phi - t1) * c12 / (l1 * l2),
                          d0 * (d1 + l1) * c1 * c12 / (l1 * l2) - d0 * math.cos(phi - t2) / l2]])

    return fields


def _body_fields(p):
    J = np.diag([p["J1"], p["J2"], p["J3"]])
    b1, b2 = np.array([1.0, 0.0, 0.0]), np.array([math.cos(p["alpha"]), math.sin(p["alpha"]), 0.0])
    rates = [-np.linalg.solve(J, p["I1"] * b1), -np.linalg.solve(J, p["I2"] * b2)]  # zero total momentum

    def fields(q):
        out = np.zeros((6, 2))
        for i, w in enumerate(rates):  # q_dot = 1/2 q * (0, omega): omega in the body frame
            out[:4, i] = 0.5 * _quat_mul(q[:4], np.concatenate([[0.0], w]))
            out[4 + i, i] = 1.0
        return out

    return fields


def _body_distance(q, qt, _p):
    e = _quat_mul(qt[:4] * np.array([1, -1, -1, -1]), q[:4] / np.linalg.norm(q[:4]))
    return max(2 * math.atan2(np.linalg.norm(e[1:]), abs(e[0])), float(np.max(np.abs(q[4:] - qt[4:]))))


def _chart_distance(angles):
    def distance(q, qt, _p):
        d = np.asarray(q, dtype=float) - np.asarray(qt, dtype=float)
        d[list(angles)] = wrap(d[list(angles)])
        return float(np.max(np.abs(d)))

    return distance


@dataclass(frozen=True)
class Replay:
    fields_of: Callable  # params -> (q -> (n, 2))
    distance: Callable  # (q, q_target, params) -> float


REPLAY = {
    "sphere": Replay(_sphere_fields, _sphere_distance),
    "monge": Replay(_monge_fields, _chart_distance(())),
    "snake": Replay(_snake_fields, _chart_distance((2, 3, 4))),
    "trailer": Replay(_trailer_fields, _chart_distance((2, 3, 4))),
    "body": Replay(_body_fields, _body_distance),
}


# --- the regions ---------------------------------------------------------------------------------


def _unit_quaternion(rng):
    q = rng.normal(size=4)  # uniform on SO(3): a normalised Gaussian quaternion
    return q / np.linalg.norm(q)


def _sphere_pair(rng, _system):
    def one():
        r, a = 5.0 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        return np.concatenate([[r * math.cos(a), r * math.sin(a)], _unit_quaternion(rng)])

    return one(), one()


def _monge_pair(rng, _system):
    def one():
        return np.array([*rng.uniform(-1, 1, 3), rng.uniform(-0.5, 1.0), rng.uniform(-1, 1)])

    return one(), one()


def _perturbed(delta):
    """q0 = the target moved by a uniform chart offset in [-delta, delta]^5."""

    def pair(target):
        def draw(rng, system):
            qt = target(rng, system)
            return system.from_chart(rng.uniform(-delta, delta, 5), qt), qt

        return draw

    return pair


def _local(lo=0.1, hi=1.0):
    """q0 within the local radius of the target: its error in (1) of homogeneous size in [lo, hi] x the radius.

    The error's direction uniform in [-1, 1]^5 normalised to homogeneous size 1, dilated to the size,
    mapped back by the target's LocalMap (crosschain.systems._local_map): the local iteration's own domain.
    """
    from crosschain._core.validate import homogeneous_size
    from crosschain.systems._local_map import local_map

    weights = np.array([1, 1, 2, 3, 3])

    def pair(target):
        def draw(rng, system):
            qt = target(rng, system)
            lmap = local_map(system, qt)
            xi = rng.uniform(-1, 1, 5)
            xi = xi / homogeneous_size(xi) ** weights * (rng.uniform(lo, hi) * lmap.local_radius) ** weights
            return system.from_chart(lmap.from_xi(xi), qt), qt

        return draw

    return pair


def _body_pair(rng, _system):
    def one():
        return np.concatenate([_unit_quaternion(rng), rng.uniform(-math.pi, math.pi, 2)])

    return one(), one()


def _snake_target(rng, _system):
    return np.array([*rng.uniform(-1, 1, 2), rng.uniform(-math.pi, math.pi), rng.uniform(0.7, 1.3),
                     rng.uniform(-1.3, -0.7)])


def _trailer_target(floor):
    def target(rng, system):
        while True:  # rejection: the relative angles within +-60 deg, the regularity at least floor
            b1, b2 = rng.uniform(-math.pi / 3, math.pi / 3, 2)
            phi = rng.uniform(-math.pi, math.pi)
            qt = np.array([*rng.uniform(-1, 1, 2), phi, phi - b1, phi - b1 - b2])
            qt[2:] = wrap(qt[2:])
            if system.regularity(qt) >= floor:
                return qt

    return target


@dataclass(frozen=True)
class SetSpec:
    model: str
    params: dict
    system: Callable
    draw: Callable  # (rng, system) -> (q0, q_target)
    region: str
    extra: dict = field(default_factory=dict)


SNAKE_DELTA = 0.01

SETS = {
    "sphere": SetSpec("sphere", {"radius": 1.0}, lambda: cs.RollingSphere(radius=1.0), _sphere_pair,
                      "q0, q_target: contact point uniform in the disc of radius 5 rho, attitude uniform on SO(3)"),
    "monge": SetSpec("monge", {}, lambda: _builtin("MongeSystem", "monge"), _monge_pair,
                     "q0, q_target uniform in the box x, y, p, z in [-1, 1], q in [-0.5, 1] (F''(q) = 1 + q >= 0.5)"),
    "snake": SetSpec("snake", {"h0": 0.5, "h1": 0.5, "h2": 0.5},
                     lambda: _builtin("ThreeLinkSnake", "snake", h0=0.5, h1=0.5, h2=0.5),
                     _perturbed(SNAKE_DELTA)(_snake_target),
                     f"equal links h = 0.5: q_target x, y in [-1, 1], theta in [-pi, pi), q1 in [0.7, 1.3], q2 in "
                     f"[-1.3, -0.7] (the zig-zag component of D != 0, |D| >= 0.63); q0 = q_target + "
                     f"[-{SNAKE_DELTA}, {SNAKE_DELTA}]^5"),
    "snake-unequal": SetSpec("snake", {"h0": 0.5, "h1": 1.0, "h2": 0.8},
                             lambda: _builtin("ThreeLinkSnake", "snake", h0=0.5, h1=1.0, h2=0.8),
                             _perturbed(SNAKE_DELTA)(_snake_target),
                             f"h = (0.5, 1.0, 0.8), the shapes and offsets of 'snake'; q0 = q_target + "
                             f"[-{SNAKE_DELTA}, {SNAKE_DELTA}]^5"),
    "trailer": SetSpec("trailer", {"d0": 0.3, "l1": 1.0, "d1": 0.3, "l2": 1.0},
                       lambda: _builtin("TwoTrailer", "trailer", d0=0.3, l1=1.0, d1=0.3, l2=1.0),
                       _local()(_trailer_target(0.005)),
                       "d0 = d1 = 0.3, l1 = l2 = 1: q_target x1, x2 in [-1, 1], phi in [-pi, pi), phi - theta1, "
                       "theta1 - theta2 in [-60, 60] deg, regularity >= 0.005 (away from Sigma: 90 % of that box); "
                       "q0 at homogeneous size [0.1, 1] x the local radius from q_target (in its map onto (1))"),
    "trailer-small": SetSpec("trailer", {"d0": 0.1, "l1": 1.0, "d1": 0.1, "l2": 1.0},
                             lambda: _builtin("TwoTrailer", "trailer", d0=0.1, l1=1.0, d1=0.1, l2=1.0),
                             _local()(_trailer_target(0.0015)),
                             "small offsets d0 = d1 = 0.1 (the paper's set (26)), l1 = l2 = 1: the angles of "
                             "'trailer', regularity >= 0.0015 (60 % of that box); q0 within the local radius "
                             "as in 'trailer'"),
    "body": SetSpec("body", {"J1": 1.0, "J2": 1.2, "J3": 1.5, "I1": 0.1, "I2": 0.1, "alpha": math.pi / 2},
                    lambda: cs.MomentumWheelBody(), _body_pair,
                    "the default body (J = diag(1, 1.2, 1.5), wheels I = 0.1 on the first two axes): q0, q_target "
                    "attitude uniform on SO(3), wheel angles uniform in [-pi, pi)"),
}
SET_INDEX = {name: k for k, name in enumerate(SETS)}
