"""Minimum-time steering (CasADi Opti + IPOPT): the yardstick of the switched law and of steering.

``min_time`` / ``min_time_norm``: the shortest time from x0 to the origin of (1) under
|u_i| <= 1 or ||u|| <= 1; ``shortest_path``: the shortest path of any (2, 3, 5) system (the rolling
sphere: its rolled distance) between two states, from the steer plan and other guesses.
"""

from crosschain.optimal._mintime import OptimalResult, min_time, min_time_norm, switched_bounds
from crosschain.optimal._shortest import Shortest, random_guess, shortest_path
from crosschain.optimal._sphere import ShortestPath, plan_guess

__all__ = ["OptimalResult", "Shortest", "ShortestPath", "min_time", "min_time_norm", "plan_guess", "random_guess",
           "shortest_path", "switched_bounds"]
