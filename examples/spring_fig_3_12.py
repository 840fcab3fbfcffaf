"""Energy against the steer spring rate (thesis Fig. 3.12)
=======================================================

Thesis Fig. 3.12: energy of the lane switch at 15 km/h against the steer spring rate,
triple pendulum on a CombiJoint seat (RMS 0.20 m), with a quadratic fit and its minimum.

Run: ``.venv/bin/python examples/spring_fig_3_12.py`` (several minutes per spring rate; the
full figure is ``nohands reproduce sprung-lane-switch``).
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import nohands

Path("results/examples").mkdir(parents=True, exist_ok=True)

springs = np.array([-5.0, -2.5, -1.0, 0.0, 1.0, 2.5, 5.0])
energies = []
for k in springs:
    run = nohands.solve("triple-combi", "lane-switch", speed=15 / 3.6, rms=0.20,
                        spring=k, profile="thesis-2025")
    energies.append(run.metrics["energy_J"])
    print(k, energies[-1])
a, b, c = np.polyfit(springs, energies, 2)
print(f"minimum of the quadratic fit at k = {-b / (2 * a):.2f} N m/rad (thesis: about -1)")
fig, ax = plt.subplots()
ax.plot(springs, energies, "o")
fine = np.linspace(springs[0], springs[-1], 101)
ax.plot(fine, np.polyval((a, b, c), fine), "--")
ax.set_xlabel("steer spring rate [N m/rad]")
ax.set_ylabel("energy [J]")
fig.savefig("results/examples/fig_3_12.png", dpi=150)
