"""Model build times: each model derived cold (empty cache, the shipped models not used) and
then loaded from the cache, and its exact-Hessian code generated and compiled quick
(``NOHANDS_COMPILE=quick``).

Run: ``.venv/bin/python benchmarks/model_build.py`` (writes benchmarks/model_build.md). The
models: the seven thesis models, then the new ones (a spherical torso, the pedalling legs,
both), and the largest with the crosswind task's lateral force at the saddle.
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from datetime import date
from functools import partial
from importlib.metadata import version
from pathlib import Path

from script_io import fail

MODELS = ("single-pin", "single-combi", "single-torso", "double-pin", "double-combi",
          "triple-pin", "triple-combi", "seat=pin,torso=spherical", "double-combi,legs=pedalling",
          "seat=pin,torso=spherical,legs=pedalling")
WIND = "seat=pin,torso=spherical,legs=pedalling"  # built again with the crosswind's force


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.error = partial(fail, "model_build")
    parser.parse_args()  # no options: anything given is an error, not ignored
    from nohands.data import data_dir

    os.environ["NOHANDS_DATA_DIR"] = str(data_dir())
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["NOHANDS_CACHE_DIR"] = tmp
        os.environ["NOHANDS_COMPILE"] = "quick"
        from nohands.config import LateralForceSpec, ModelSpec, parse_model
        from nohands.model import build, build_model
        from nohands.ocp.exact import interval_functions

        shipped = {path.name.removesuffix(".pkl.xz") for path in build.SHIPPED.glob("*.pkl.xz")}
        build.SHIPPED = Path(tmp) / "none"  # derive every model, shipped or not
        rows = []
        specs = [(name, name, False) for name in MODELS]
        specs.append((f"{WIND} + crosswind force", WIND, True))
        for label, name, wind in specs:
            spec = ModelSpec(rider=parse_model(name),
                             lateral_force=LateralForceSpec() if wind else None)
            start = time.perf_counter()
            model = build_model(spec)
            cold = time.perf_counter() - start
            assert not model.from_cache
            warm = _cached_seconds(name, wind)
            cached = build_model(spec)
            start = time.perf_counter()
            interval_functions(cached)
            code = time.perf_counter() - start
            ships = "yes" if build.model_cache_key(spec) in shipped else "no"
            rows.append((label, len(model.states), cold, model.build_seconds, warm, code, ships))
            print(f"{label:14s} states {len(model.states):2d}  cold {cold:6.1f} s "
                  f"(Kane {model.build_seconds:5.1f} s)  cached {warm:5.2f} s  code "
                  f"{code:5.1f} s", flush=True)
    lines = [
        "# Model build times", "",
        f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} "
        f"cores, Python {sys.version.split()[0]}, sympy {version('sympy')}, symbrim "
        f"{version('symbrim')}.", "",
        "`.venv/bin/python benchmarks/model_build.py`: each model built with an empty cache "
        "(symbrim assembly + Kane's equations + pickle), then loaded from the cache in a new "
        "process; then its "
        "exact-Hessian interval functions translated, generated as C and compiled quick "
        "(-O0, the three files side by side). Cold build = cold + code. A model the package "
        "ships (src/nohands/model/shipped/) is not derived on a user's machine: an empty "
        "cache takes the shipped file.", "",
        "| model | states | cold [s] | of which equations [s] | cached [s] | code + quick "
        "compile [s] | cold build [s] | shipped |",
        "|---|---|---|---|---|---|---|---|",
        *(f"| {n} | {s} | {c:.1f} | {k:.1f} | {w:.2f} | {g:.1f} | {c + g:.1f} | {h} |"
          for n, s, c, k, w, g, h in rows),
        "",
    ]
    Path(__file__).with_name("model_build.md").write_text("\n".join(lines))


def _cached_seconds(name: str, wind: bool) -> float:
    """Seconds a new process takes to load the model from the cache (its imports not
    counted)."""
    code = ("import time, nohands\n"
            "from nohands.config import LateralForceSpec, ModelSpec, parse_model\n"
            "from nohands.model import build_model\n"
            f"spec = ModelSpec(rider=parse_model({name!r}), "
            f"lateral_force=LateralForceSpec() if {wind} else None)\n"
            "start = time.perf_counter()\n"
            "assert build_model(spec).from_cache\n"
            "print(time.perf_counter() - start)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return float(done.stdout.split()[-1])


if __name__ == "__main__":
    main()
