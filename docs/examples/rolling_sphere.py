"""
The rolling sphere
==================

A ball rolling on a plane without slipping or spinning (Fig. 1 of the paper) is steered to a
target position and orientation through the normal form (1): ``crosschain.systems.RollingSphere``
and ``crosschain.steer``. The plan is a sequence of constant inputs (the velocity of the contact
point), each held on its segment and applied to the exact kinematics of the ball.
"""

import math

import numpy as np

import crosschain
from crosschain import plots
from crosschain.systems import RollingSphere

ball = RollingSphere(radius=1.0)
# start at the origin, upright; target: 0.5 to the right, turned 45 degrees about the vertical
q0 = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
half = math.pi / 8  # half of a 45 degree turn
q_target = np.array([0.5, 0.2, math.cos(half), 0.0, 0.0, math.sin(half)])
result = crosschain.steer(ball, q0, q_target)
print(f"reached: {result.reached}; position error {result.position_error:.1e}, "
      f"angle error {result.angle_error:.1e} rad after {result.time:.2f} s, "
      f"{result.iterations} local iterations")

# %%
# The contact path, the inputs and the error after each iteration
# ---------------------------------------------------------------

fig = plots.plot_steer(result)
