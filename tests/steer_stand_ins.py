"""Stand-ins for the built-in systems that crosschain.systems does not hold yet (tests of the steering only).

Each is a crosschain.systems.System from its two fields written as CasADi expressions in the state
coordinates (the issue's formulas), the chart s = q - q_ref (angles wrapped by the base class).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from crosschain.systems import System
from crosschain.systems._local_map import field_jets, hall_frame_from_jets

CHUNK = 256


class FieldSystem(System):
    def __init__(self, name, state_names, fields_of, angles=(), params=None):
        self.name = name
        self.state_names = tuple(state_names)
        self.angles = tuple(angles)
        self._params = dict(params or {})
        q = ca.SX.sym("q", 5)
        self._fq = ca.Function("fields", [q], [ca.horzcat(*fields_of(q))])

    @property
    def params(self):
        return self._params

    def _fields_batch(self, q):
        return np.array([np.array(self._fq(r)) for r in q])

    def _hall_batch(self, q):
        return np.array([hall_frame_from_jets(*field_jets(self, r)) for r in q])

    def _casadi_chart_fields(self):
        s, q_ref = ca.SX.sym("s", 5), ca.SX.sym("q_ref", 5)
        return ca.Function("chart_fields", [s, q_ref], [self._fq(q_ref + s)], ["s", "q_ref"], ["fields"])

    def _flow(self, q, u, h):
        self._held_flow._last = abs(h)  # HeldFlow carries the last step over: after a hold of 1e-17 it gives up
        return self._held_flow(q, u, h)

    def rollout(self, q0, t, u):
        """One extrapolation step per hold, CHUNK holds per CasADi call; HeldFlow where the estimate is large."""
        from crosschain.systems._integrate import ATOL, RTOL, extrapolation_step

        if not hasattr(self, "_chunk"):
            self._chunk = extrapolation_step(self._casadi_rhs(), 5).mapaccum(CHUNK)
        q = self.state(q0, "q0")
        h, u = np.diff(np.asarray(t, float)), np.asarray(u, float).reshape(-1, 2)
        out = [q[None, :]]
        for a in range(0, len(h), CHUNK):
            hh, uu = np.zeros(CHUNK), np.zeros((CHUNK, 2))
            k = min(CHUNK, len(h) - a)
            hh[:k], uu[:k] = h[a:a + k], u[a:a + k]
            Q, E = self._chunk(q, uu.T, hh[None, :])
            Q, E = np.array(Q).T[:k], np.array(E).T[:k]
            bad = np.flatnonzero(~(np.abs(E) <= ATOL + RTOL * np.abs(Q)).all(axis=1))
            if len(bad):
                j = bad[0]
                out.append(Q[:j])
                q = Q[j - 1] if j else q
                for i in range(a + j, len(h)):
                    q = self._flow(q, u[i], h[i])
                    out.append(q[None, :])
                return np.concatenate(out)
            out.append(Q)
            q = Q[-1]
        return np.concatenate(out)

    def _casadi_rhs(self):
        q, u = ca.SX.sym("q", 5), ca.SX.sym("u", 2)
        return ca.Function("rhs", [q, u], [self._fq(q) @ u])


def monge():
    def fields(q):
        p, qq = q[2], q[3]
        F = qq**2 / 2 + qq**3 / 6
        return ca.vertcat(1, p, qq, 0, F), ca.vertcat(0, 0, 0, 1, 0)

    return FieldSystem("monge", ("x", "y", "p", "q", "z"), fields)


def snake(h0=0.5, h1=0.5, h2=0.5):
    def fields(q):
        th, q1, q2 = q[2], q[3], q[4]
        D = h0 * ca.sin(q2) - h1 * ca.sin(q1 - q2) - h2 * ca.sin(q1)
        a = h0 * (h1 * ca.cos(q1 - q2) + h2 * ca.cos(q1))
        b = h2 * (h0 * ca.cos(q1) + h1)
        g1 = ca.vertcat(-a * ca.cos(th) / D, -a * ca.sin(th) / D, (h1 * ca.sin(q1 - q2) + h2 * ca.sin(q1)) / D, 1, 0)
        g2 = ca.vertcat(-b * ca.cos(th) / D, -b * ca.sin(th) / D, h2 * ca.sin(q1) / D, 0, 1)
        return g1, g2

    return FieldSystem("snake", ("x", "y", "theta", "q1", "q2"), fields, angles=(2, 3, 4),
                       params={"h0": h0, "h1": h1, "h2": h2})


def trailer(d0=0.3, l1=1.0, d1=0.3, l2=1.0):
    def fields(q):
        phi, t1, t2 = q[2], q[3], q[4]
        f1 = ca.vertcat(ca.cos(phi), ca.sin(phi), 0, ca.sin(phi - t1) / l1,
                        ca.sin(phi - t2) / l2 - (d1 + l1) * ca.sin(phi - t1) * ca.cos(t1 - t2) / (l1 * l2))
        f2 = ca.vertcat(0, 0, 1, -d0 * ca.cos(phi - t1) / l1,
                        d0 * (d1 + l1) * ca.cos(phi - t1) * ca.cos(t1 - t2) / (l1 * l2) - d0 * ca.cos(phi - t2) / l2)
        return f1, f2

    return FieldSystem("trailer", ("x1", "x2", "phi", "theta1", "theta2"), fields, angles=(2, 3, 4),
                       params={"d0": d0, "l1": l1, "d1": d1, "l2": l2})
