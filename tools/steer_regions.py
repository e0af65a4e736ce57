"""The regions of the steering sweeps (tools/steer_sweep.py) and the independent replay models.

A set is a system, its parameters and a region of its regular set from which a pair (q0, q_target)
is drawn; the replay model is the system's two fields written here from their published form (the
issue's formulas, the sphere's quaternion kinematics), sharing no code with crosschain.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

import crosschain.systems as cs


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


# --- independent replay models -------------------------------------------------------------------


def _quat_mul(a, b):
    aw, av, bw, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)])


def _sphere_rhs(p):
    rho = p["radius"]

    def rhs(q, u):  # omega = (-u2, u1, 0) / rho (space frame); q_dot = 1/2 (0, omega) * q
        wx, wy = -u[1] / rho, u[0] / rho
        a, b, c, d = q[2], q[3], q[4], q[5]
        return [u[0], u[1], -0.5 * (wx * b + wy * c), 0.5 * (a * wx + wy * d), 0.5 * (a * wy - wx * d),
                0.5 * (wx * c - wy * b)]

    return rhs


def _sphere_distance(q, qt, p):
    e = _quat_mul(q[2:] / np.linalg.norm(q[2:]), qt[2:] * np.array([1, -1, -1, -1]))
    angle = 2 * math.atan2(np.linalg.norm(e[1:]), abs(e[0]))
    return max(math.hypot(q[0] - qt[0], q[1] - qt[1]) / p["radius"], angle)


def _monge_rhs(_p):
    return lambda q, u: [u[0], q[2] * u[0], q[3] * u[0], u[1], (q[3] ** 2 / 2 + q[3] ** 3 / 6) * u[0]]


def _snake_rhs(p):
    h0, h1, h2 = p["h0"], p["h1"], p["h2"]

    def rhs(q, u):
        th, q1, q2 = q[2], q[3], q[4]
        D = h0 * math.sin(q2) - h1 * math.sin(q1 - q2) - h2 * math.sin(q1)
        a, b = h0 * (h1 * math.cos(q1 - q2) + h2 * math.cos(q1)), h2 * (h0 * math.cos(q1) + h1)
        speed = -(a * u[0] + b * u[1]) / D
        return [speed * math.cos(th), speed * math.sin(th),
                ((h1 * math.sin(q1 - q2) + h2 * math.sin(q1)) * u[0] + h2 * math.sin(q1) * u[1]) / D, u[0], u[1]]

    return rhs


def _trailer_rhs(p):
    d0, l1, d1, l2 = p["d0"], p["l1"], p["d1"], p["l2"]

    def rhs(q, u):
        phi, t1, t2 = q[2], q[3], q[4]
        c1, c12 = math.cos(phi - t1), math.cos(t1 - t2)
        return [math.cos(phi) * u[0], math.sin(phi) * u[0], u[1],
                math.sin(phi - t1) / l1 * u[0] - d0 * c1 / l1 * u[1],
                (math.sin(phi - t2) / l2 - (d1 + l1) * math.sin(phi - t1) * c12 / (l1 * l2)) * u[0]
                + (d0 * (d1 + l1) * c1 * c12 / (l1 * l2) - d0 * math.cos(phi - t2) / l2) * u[1]]

    return rhs


def _body_rhs(p):
    J = np.diag([p["J1"], p["J2"], p["J3"]])
    b1, b2 = np.array([1.0, 0.0, 0.0]), np.array([math.cos(p["alpha"]), math.sin(p["alpha"]), 0.0])
    r1, r2 = (-np.linalg.solve(J, p["I1"] * b1)).tolist(), (-np.linalg.solve(J, p["I2"] * b2)).tolist()  # zero momentum

    def rhs(q, u):  # omega = u1 r1 + u2 r2 in the body frame; q_dot = 1/2 q * (0, omega)
        wx, wy, wz = (r1[k] * u[0] + r2[k] * u[1] for k in range(3))
        a, b, c, d = q[0], q[1], q[2], q[3]
        return [-0.5 * (b * wx + c * wy + d * wz), 0.5 * (a * wx + c * wz - d * wy), 0.5 * (a * wy + d * wx - b * wz),
                0.5 * (a * wz + b * wy - c * wx), u[0], u[1]]

    return rhs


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
    rhs_of: Callable  # params -> ((q, u) -> q_dot as a list of floats)
    distance: Callable  # (q, q_target, params) -> float


REPLAY = {
    "sphere": Replay(_sphere_rhs, _sphere_distance),
    "monge": Replay(_monge_rhs, _chart_distance(())),
    "snake": Replay(_snake_rhs, _chart_distance((2, 3, 4))),
    "trailer": Replay(_trailer_rhs, _chart_distance((2, 3, 4))),
    "body": Replay(_body_rhs, _body_distance),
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
    "monge": SetSpec("monge", {}, lambda: cs.MongeSystem(), _monge_pair,
                     "q0, q_target uniform in the box x, y, p, z in [-1, 1], q in [-0.5, 1] (F''(q) = 1 + q >= 0.5)"),
    "snake": SetSpec("snake", {"h0": 0.5, "h1": 0.5, "h2": 0.5},
                     lambda: cs.ThreeLinkSnake(h0=0.5, h1=0.5, h2=0.5),
                     _perturbed(SNAKE_DELTA)(_snake_target),
                     f"equal links h = 0.5: q_target x, y in [-1, 1], theta in [-pi, pi), q1 in [0.7, 1.3], q2 in "
                     f"[-1.3, -0.7] (the zig-zag component of D != 0, |D| >= 0.63); q0 = q_target + "
                     f"[-{SNAKE_DELTA}, {SNAKE_DELTA}]^5"),
    "snake-unequal": SetSpec("snake", {"h0": 0.5, "h1": 1.0, "h2": 0.8},
                             lambda: cs.ThreeLinkSnake(h0=0.5, h1=1.0, h2=0.8),
                             _perturbed(SNAKE_DELTA)(_snake_target),
                             f"h = (0.5, 1.0, 0.8), the shapes and offsets of 'snake'; q0 = q_target + "
                             f"[-{SNAKE_DELTA}, {SNAKE_DELTA}]^5"),
    "trailer": SetSpec("trailer", {"d0": 0.3, "l1": 1.0, "d1": 0.3, "l2": 1.0},
                       lambda: cs.TwoTrailer(d0=0.3, l1=1.0, d1=0.3, l2=1.0),
                       _local()(_trailer_target(0.005)),
                       "d0 = d1 = 0.3, l1 = l2 = 1: q_target x1, x2 in [-1, 1], phi in [-pi, pi), phi - theta1, "
                       "theta1 - theta2 in [-60, 60] deg, regularity >= 0.005 (away from Sigma: 90 % of that box); "
                       "q0 at homogeneous size [0.1, 1] x the local radius from q_target (in its map onto (1))"),
    "trailer-small": SetSpec("trailer", {"d0": 0.1, "l1": 1.0, "d1": 0.1, "l2": 1.0},
                             lambda: cs.TwoTrailer(d0=0.1, l1=1.0, d1=0.1, l2=1.0),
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
