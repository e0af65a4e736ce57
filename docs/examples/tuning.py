"""
Tuning the law for one initial state
====================================

alpha, gamma, the pre-rotation theta and the plan (direction of travel, point of D2) are free
choices of the law: every choice reaches the origin, in different times. ``crosschain.tuning.tune``
simulates the candidates on the closed-form engine and keeps the fastest (its cost is a row of
the benchmark table on the performance page); the smaller search below keeps this page quick.
"""

import math

import numpy as np

import crosschain
from crosschain import plots
from crosschain.tuning import tune

x0 = crosschain.PAPER_X0
choice = tune(x0, alphas=(0.5, 1.0, 2.0), directions=(0,), d2_points=(0,))
print(choice)

# %%
# The tuned run against the default one
# -------------------------------------
# The design of the choice goes back into ``crosschain.simulate``; both runs are drawn: the
# distance to the origin, and the input norm that each uses to get there.

tuned = crosschain.simulate(x0, design=choice.design)
default = crosschain.simulate(x0, alpha=1.0, gamma=math.pi)
print(f"default: alpha = 1, gamma = pi: t_final = {default.t_final:.3f} s, peak ||u|| = {default.u_peak:.2f}")
print(f"tuned:   alpha = {tuned.alpha:g}, gamma = {tuned.gamma}, theta = {tuned.theta:.3f}: "
      f"t_final = {tuned.t_final:.3f} s, peak ||u|| = {tuned.u_peak:.2f} "
      f"({default.t_final / tuned.t_final:.2f}x faster)")

import matplotlib.pyplot as plt

plots.use_style()
fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, layout="constrained")
for run, name, color in ((default, "default", "0.4"), (tuned, "tuned", "tab:blue")):
    norm = np.linalg.norm(run.x, axis=1)
    keep = norm > 0  # the origin itself has no logarithm
    gamma = r"\pi" if run.gamma else "0"
    a1.semilogy(run.t[keep], norm[keep], color=color,
                label=rf"{name}: $\alpha = {run.alpha:g}$, $\gamma = {gamma}$, $T = {run.t_final:.2f}$ s")
    a2.plot(run.t, np.hypot(run.u[:, 0], run.u[:, 1]), color=color, label=name)
a1.set_ylabel(r"$\|x\|_2$ [-]")
a1.set_title("distance to the origin")
a1.legend()
a2.set_ylabel(r"$\|u\|_2$ [1/s]")
a2.set_xlabel("$t$ [s]")
a2.set_title("input norm")
a2.legend()

# %%
# The tuned run in full
# ---------------------

fig = plots.plot_trajectory(tuned)
