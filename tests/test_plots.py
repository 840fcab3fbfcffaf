"""Figures: per-figure functions draw into ``ax`` and return it, with titles naming the run,
a "NOT CONVERGED" stamp, the solve's bounds and the turn's handedness; the benchmark's
eigenvalue modes are named. Solutions are made up (no solve)."""
from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from nohands import plots
from nohands.errors import InputError
from nohands.model.assembly import describe
from nohands.ocp.paths import make_path
from nohands.ocp.solution import Outcome, Solution
from nohands.spec import run_spec

KINDS = ("path", "bicycle", "rider", "inputs", "energy")
BENCHMARK_WEAVE, BENCHMARK_CAPSIZE = 4.2924, 6.0243  # Meijaard et al. 2007


def fake_solution(converged: bool = True, task: str = "turn", profile: str = "default",
                  **options) -> Solution:
    """A Solution of made-up arrays: the path's track, roll near its 45 deg bound, the seat
    slide near its 0.1 m bound and torques near their 500 N m bound."""
    spec = run_spec(model="double-combi", task=task, speed=4.0, spring=3.0, profile=profile,
                    **options)
    variables = describe(spec.model)
    states = tuple(v.name for v in variables if v.kind in ("coordinate", "speed"))
    inputs = tuple(v.name for v in variables if v.kind == "input")
    known = tuple(v.name for v in variables if v.kind == "known")
    n = 40
    s = np.linspace(0.0, 1.0, n)
    track = make_path(spec.task.path).sample(n)
    data = {name: 0.05 * np.sin(2 * np.pi * s * (i + 1)) for i, name in enumerate(states)}
    data.update(x=track[:, 0], y=track[:, 1] + 0.05 * np.sin(6 * s),
                roll=np.deg2rad(40.0) * np.sin(np.pi * s), seat_shift=0.09 * np.sin(np.pi * s))
    torques = np.column_stack([480.0 * np.sin(2 * np.pi * s + i) for i in range(len(inputs))])
    outcome = Outcome(0 if converged else -1, "Optimal Solution Found." if converged else
                      "Maximum Number of Iterations Exceeded.", converged, 1.0, 42, "exact",
                      False, 1000.0)
    return Solution(np.linspace(0.0, spec.task.duration, n),
                    np.column_stack([data[name] for name in states]), states, torques, inputs,
                    np.full((n, len(known)), 50.0), known, spec=spec, outcome=outcome,
                    metrics={"rms_m": 0.05, "energy_J": 12.3})


def texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def bound_lines(ax) -> list[str]:
    return [line.get_gid() for line in ax.lines if (line.get_gid() or "").startswith("bound:")]


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("kind", KINDS)
def test_each_figure_returns_its_axes_titled_by_the_run(kind):
    solution = fake_solution()
    fig, given = plt.subplots()
    ax = solution.plot(kind, ax=given)
    assert ax is given and ax.figure is fig
    title = ax.get_title()
    for part in ("double-combi", "turn", "14.4 km/h", "default profile", "k = 3 N m/rad"):
        assert part in title
    assert not any("NOT CONVERGED" in t for t in texts(ax))
    assert plots.FIGURES[kind](solution) is not None  # makes its own axes


@pytest.mark.parametrize("kind", KINDS)
def test_a_run_that_did_not_converge_is_stamped(kind):
    ax = fake_solution(converged=False).plot(kind)
    assert any("NOT CONVERGED" in t for t in texts(ax))


def test_the_turn_is_drawn_with_y_to_the_right():
    """Moore's ground frame: y to the right, so y points down in a view from above."""
    ax = fake_solution().plot("path")
    assert ax.yaxis_inverted() and "right" in ax.get_ylabel()
    assert {"bound:x:lower", "bound:x:upper", "bound:y:lower", "bound:y:upper"} <= set(
        bound_lines(ax))


def test_bounds_are_the_solves():
    solution = fake_solution()
    bounds = plots.run_bounds(solution.spec)
    assert bounds["roll"] == pytest.approx((-np.pi / 4, np.pi / 4))
    assert bounds["seat_torque"] == (-500.0, 500.0)
    assert "bound:roll:upper" in bound_lines(solution.plot("bicycle"))
    assert "bound:seat_torque:upper" in bound_lines(solution.plot("inputs"))
    rider = solution.plot("rider")
    twin = [a for a in rider.figure.axes if a is not rider]
    assert "bound:seat_shift:upper" in bound_lines(twin[0])
    # the reference code's bounds under thesis-2025 (lane switch y in [-0.4, X_lat + 0.4])
    reference = plots.run_bounds(fake_solution(task="lane-switch", profile="thesis-2025").spec)
    assert reference["y"] == pytest.approx((-0.4, 2.4))
    # a task override
    override = plots.run_bounds(fake_solution(bounds={"roll": [-0.1, 0.1]}).spec)
    assert override["roll"] == (-0.1, 0.1)


def test_plot_run_writes_every_figure(tmp_path):
    written = plots.plot_run(fake_solution(converged=False, task="crosswind"), tmp_path)
    assert [p.name for p in written] == ["path.png", "bicycle.png", "rider.png", "torques.png",
                                         "energy.png", "wind.png"]
    assert all(p.stat().st_size > 10_000 for p in written)


def test_unknown_figure_is_an_input_error():
    with pytest.raises(InputError, match="unknown figure 'speed'"):
        fake_solution().plot("speed")
    import dataclasses

    with pytest.raises(InputError, match="no run specification"):
        dataclasses.replace(fake_solution(), spec=None).plot("path")


@pytest.fixture(scope="module")
def benchmark(data_path):
    from nohands.analysis.stability import stability

    return stability("rigid", bicycle="Benchmark", rider=None,
                     speeds=np.linspace(0.0, 10.0, 41))


def test_benchmark_modes_are_named_and_tracked(benchmark):
    assert benchmark.weave_speed == pytest.approx(BENCHMARK_WEAVE, abs=1e-4)
    assert benchmark.capsize_speed == pytest.approx(BENCHMARK_CAPSIZE, abs=1e-4)
    modes = benchmark.modes
    assert set(modes) == {"weave", "capsize", "caster"} and len(modes["weave"]) == 2
    weave = benchmark.mode_values("weave")
    low, high = benchmark.speeds < 0.5, benchmark.speeds > 1.0
    assert np.all(np.abs(weave[low].imag) < 1e-9) and np.all(weave[low].real > 0)  # two roots
    assert np.all(np.abs(weave[high].imag) > 0.1)  # ... that coalesce into the weave pair
    assert np.allclose(weave[high, 0], np.conj(weave[high, 1]))
    capsize, caster = benchmark.mode_values("capsize")[:, 0], benchmark.mode_values("caster")
    assert np.all(np.abs(capsize.imag) < 1e-9) and capsize[0].real == pytest.approx(-3.13, 0.01)
    assert caster[-1, 0].real < -20 and np.all(np.diff(caster[:, 0].real) < 0)
    assert benchmark.to_dict()["modes"] == {k: list(v) for k, v in modes.items()}


def test_benchmark_eigenvalue_plot(benchmark, tmp_path):
    _, given = plt.subplots()
    ax = benchmark.plot(ax=given)
    assert ax is given
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"weave", "capsize", "caster"} <= set(labels)
    low, high = ax.get_ylim()
    for name in ("weave", "capsize"):  # never clipped
        values = benchmark.mode_values(name)
        assert low <= values.real.min() and values.real.max() <= high
        assert np.abs(values.imag).max() <= high
    assert benchmark.mode_values("caster").real.min() < low
    assert any(t.startswith("caster to") for t in texts(ax))  # the clipped caster is noted
    assert "Benchmark" in ax.get_title() and "k = 0" in ax.get_title()
    assert plots.plot_stability(benchmark, tmp_path / "stability.png").stat().st_size > 10_000


def test_default_run_folder_names_every_option():
    from nohands.cli import _run_folder

    args = argparse.Namespace(speed=4.0)
    base = _run_folder(run_spec(model="double-combi", task="turn", speed=4.0), args)
    assert base.startswith("results/double-combi_turn_14.4kmh_default_k0_w")
    spring = _run_folder(run_spec(model="double-combi", task="turn", speed=4.0, spring=5.0),
                         args)
    assert "_k5_" in spring
    nodes = _run_folder(run_spec(model="double-combi", task="turn", speed=4.0, nodes=100), args)
    assert "_n100_" in nodes
    rms = _run_folder(run_spec(model="double-combi", task="turn", speed=4.0, rms=0.1), args)
    assert "_rms0.1_" in rms
    seeded = _run_folder(run_spec(model="double-combi", task="turn", speed=4.0, seed=3,
                                  starts=2), args)
    assert len({base, spring, nodes, rms, seeded}) == 5
    assert base == _run_folder(run_spec(model="double-combi", task="turn", speed=4.0), args)
