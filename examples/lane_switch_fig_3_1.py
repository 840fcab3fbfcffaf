"""Energy of the double lane switch against speed (thesis Fig. 3.1)
================================================================

Thesis Fig. 3.1 (part): energy of the double lane switch against speed, single pendulum on
a pin and on a CombiJoint seat, thesis-2025 profile, RMS 0.10 m.

Run: ``.venv/bin/python examples/lane_switch_fig_3_1.py`` (several minutes per case; the
full figure is ``nohands reproduce table-3.1``).
"""
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

import nohands
from nohands.studies.reproduce import DURATIONS, TABLE_3_1

Path("results/examples").mkdir(parents=True, exist_ok=True)

speeds = (10.0, 14.0, 19.5)
fig, ax = plt.subplots()
for i, model in enumerate(("single-pin", "single-combi")):
    energies = []
    for speed in speeds:
        run = nohands.solve(model, "lane-switch", duration=DURATIONS[speed],
                            profile="thesis-2025", rms=0.10)
        energies.append(run.metrics["energy_J"] if run.converged else float("nan"))
        print(model, speed, energies[-1])
    ax.plot(speeds, energies, "-o", color=f"C{i}", label=f"{model} (nohands)")
    ax.plot(list(DURATIONS), TABLE_3_1[model], "--x", color=f"C{i}", label=f"{model} (thesis)")
ax.set_xlabel("speed [km/h]")
ax.set_ylabel("energy [J]")
ax.legend()
fig.savefig("results/examples/fig_3_1.png", dpi=150)
