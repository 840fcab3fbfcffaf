"""Riding through the crosswind (thesis Fig. 3.11)
===============================================

Thesis Fig. 3.11: riding through the crosswind at 12, 18 and 25 km/h, double pendulum on
a CombiJoint seat (w_t = 100).

Run: ``.venv/bin/python examples/crosswind_fig_3_11.py`` (a few minutes per speed).
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import nohands

Path("results/examples").mkdir(parents=True, exist_ok=True)

fig, (top, bottom) = plt.subplots(2, 1, sharex=True)
for speed in (12.0, 18.0, 25.0):
    run = nohands.solve("double-combi", "crosswind", speed=speed / 3.6,
                        profile="thesis-2025")
    print(speed, "max deviation", run.metrics["max_lateral_deviation_m"], "(thesis:",
          {12.0: 1.41, 18.0: 1.10, 25.0: 0.80}[speed], ")")
    top.plot(run["x"], run["y"], label=f"{speed:g} km/h")
    bottom.plot(run["x"], np.rad2deg(run["seat_lean"]), label=f"{speed:g} km/h")
top.set_ylabel("y [m]")
bottom.set_ylabel("seat lean [deg]")
bottom.set_xlabel("x [m]")
top.legend()
fig.savefig("results/examples/fig_3_11.png", dpi=150)
