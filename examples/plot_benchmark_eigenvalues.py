"""Benchmark bicycle: eigenvalues against speed
==============================================

The Meijaard et al. (2007) benchmark bicycle without a rider (``rider=None``): the real and
imaginary parts of its eigenvalues from 0 to 10 m/s, with the weave and capsize speeds that
bound its self-stable speed range (the benchmark's 4.292 and 6.024 m/s).

Run: ``.venv/bin/python examples/plot_benchmark_eigenvalues.py`` (seconds once the model is
cached).
"""
import matplotlib.pyplot as plt
import numpy as np

import nohands
from nohands.plots import plot_eigenvalues

result = nohands.stability("rigid", bicycle="Benchmark", rider=None,
                           speeds=np.linspace(0.0, 10.0, 101))
print(f"weave {result.weave_speed:.3f} m/s, capsize {result.capsize_speed:.3f} m/s "
      "(Meijaard et al. 2007: 4.292 and 6.024)")

fig, ax = plt.subplots(figsize=(7.5, 4.5))
plot_eigenvalues(result, ax=ax)
ax.set_title("Benchmark bicycle (Meijaard et al. 2007)")
plt.show()
