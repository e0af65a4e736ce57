"""Minimum-time steering (CasADi Opti + IPOPT): the yardstick of the switched law and of steering.

``min_time`` / ``min_time_norm``: the shortest time from x0 to the origin of (1) under
|u_i| <= 1 or ||u|| <= 1; ``shortest_path``: the shortest rolled distance of the rolling sphere.
"""

from crosschain.optimal._mintime import OptimalResult, min_time, min_time_norm, switched_bounds
from crosschain.optimal._sphere import ShortestPath, plan_guess, shortest_path

__all__ = ["OptimalResult", "ShortestPath", "min_time", "min_time_norm", "plan_guess", "shortest_path",
           "switched_bounds"]
