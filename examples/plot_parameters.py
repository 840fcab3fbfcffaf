"""Parameters of a bicycle and rider
===================================

Every body of the Browser bicycle with the rider Jason (``default`` profile, double-pendulum
upper body): mass, mass centre and the diagonal of the central inertia in the benchmark frame
(x forward, z down), as ``nohands params`` prints them, and the masses as a bar chart.

Run: ``.venv/bin/python examples/plot_parameters.py`` (seconds).
"""
import matplotlib.pyplot as plt

import nohands

parameters = nohands.load_parameters("Browser", "Jason", "default",
                                     nohands.parse_model("double-combi"))
bodies = parameters.bodies()

print(f"{'body':<14}{'mass':>8}{'x':>8}{'z':>8}{'Ixx':>8}{'Iyy':>8}{'Izz':>8}")
for name, body in bodies.items():
    (x, _, z), inertia = body.com, body.inertia
    print(f"{name:<14}{body.mass:8.2f}{x:8.3f}{z:8.3f}"
          f"{inertia[0][0]:8.3f}{inertia[1][1]:8.3f}{inertia[2][2]:8.3f}")
print(f"total mass {sum(b.mass for b in bodies.values()):.2f} kg")

fig, ax = plt.subplots(figsize=(7.0, 3.5))
ax.barh(list(bodies), [b.mass for b in bodies.values()], color="C0")
ax.invert_yaxis()
ax.set_xlabel("mass [kg]")
ax.set_title("Browser + Jason, default profile, double-combi")
fig.tight_layout()
plt.show()
