"""The scripts in examples/ run as a user runs them, each in its own folder (tmp_path), so
their output (``results/examples/...``) lands there. The stability figure (seconds)
and ``plot_parameters`` run by default (the documentation build, tests/test_docs_build.py,
executes both ``plot_*`` examples and checks the benchmark eigenvalues' output); the
benchmark eigenvalues as a script and the optimal-control figures (minutes to hours) are
marked slow."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SLOW = {  # the long examples and the figure each writes
    "crosswind_fig_3_11.py": "fig_3_11.png",
    "lane_switch_fig_3_1.py": "fig_3_1.png",
    "spring_fig_3_12.py": "fig_3_12.png",
    "trail_study.py": "trail_study.png",
}


def run_example(name: str, folder: Path, timeout: float | None = None) -> str:
    """Run ``examples/<name>`` with ``folder`` as the working directory; its stdout."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(EXAMPLES / name)], cwd=folder, env=env,
                          capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{name} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_every_example_is_tested():
    tested = {"stability_fig_1_3.py", "plot_benchmark_eigenvalues.py", "plot_parameters.py",
              *SLOW}
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested


def test_stability_fig_1_3(tmp_path, data_path):
    out = run_example("stability_fig_1_3.py", tmp_path, timeout=600)
    weave, capsize = map(float, re.search(r"weave ([\d.]+) m/s, capsize ([\d.]+)", out).groups())
    assert weave == pytest.approx(5.15, rel=0.01)      # thesis Fig. 1.3
    assert capsize == pytest.approx(7.70, rel=0.01)
    figure = tmp_path / "results" / "examples" / "fig_1_3.png"
    assert figure.stat().st_size > 10_000


@pytest.mark.slow
def test_plot_benchmark_eigenvalues(tmp_path, data_path):
    """Slow: the default run executes this example in the gallery (tests/test_docs_build.py)
    and finds the same weave and capsize speeds in its output."""
    out = run_example("plot_benchmark_eigenvalues.py", tmp_path, timeout=600)
    weave, capsize = map(float, re.search(r"weave ([\d.]+) m/s, capsize ([\d.]+)", out).groups())
    assert weave == pytest.approx(4.292, abs=1e-3)      # Meijaard et al. (2007)
    assert capsize == pytest.approx(6.024, abs=1e-3)


def test_plot_parameters(tmp_path, data_path):
    out = run_example("plot_parameters.py", tmp_path, timeout=600)
    rows = {line.split()[0] for line in out.splitlines()[1:-1]}
    assert {"rear_frame", "front_frame", "lower_torso", "upper_torso", "head"} <= rows
    assert 90 < float(re.search(r"total mass ([\d.]+) kg", out).group(1)) < 115


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SLOW))
def test_optimal_control_example(name, tmp_path, data_path):
    run_example(name, tmp_path)
    assert (tmp_path / "results" / "examples" / SLOW[name]).stat().st_size > 10_000
