"""Eigenvalues of the Browser and a rigid rider (thesis Fig. 1.3)
==============================================================

Thesis Fig. 1.3: eigenvalues of the Browser with a rigid Jason against speed.

Run: ``.venv/bin/python examples/stability_fig_1_3.py`` (about 10 s).
"""
import numpy as np

import nohands
from nohands.plots import plot_stability

result = nohands.stability("rigid", speeds=np.linspace(0.0, 10.0, 101))
print(f"weave {result.weave_speed:.3f} m/s, capsize {result.capsize_speed:.3f} m/s "
      "(thesis: 5.15 and 7.70)")
print(plot_stability(result, "results/examples/fig_1_3.png"))
