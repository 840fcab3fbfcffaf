"""Model build times: each model built cold (empty cache) and then from the cache, and its
exact-Hessian code generated and compiled quick (``NOHANDS_COMPILE=quick``).

Run: ``.venv/bin/python benchmarks/model_build.py`` (writes benchmarks/model_build.md). The
models: the seven thesis models, then the new ones (a spherical torso, the pedalling legs).
"""
from __future__ import annotations

import os
import platform
import sys
import tempfile
import time
from datetime import date
from importlib.metadata import version
from pathlib import Path

MODELS = ("single-pin", "single-combi", "single-torso", "double-pin", "double-combi",
          "triple-pin", "triple-combi", "seat=pin,torso=spherical", "double-combi,legs=pedalling")


def main() -> None:
    from nohands.data import data_dir

    os.environ["NOHANDS_DATA_DIR"] = str(data_dir())
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["NOHANDS_CACHE_DIR"] = tmp
        os.environ["NOHANDS_COMPILE"] = "quick"
        from nohands.config import ModelSpec, parse_model
        from nohands.model import build_model
        from nohands.ocp.exact import interval_functions

        rows = []
        for name in MODELS:
            spec = ModelSpec(rider=parse_model(name))
            start = time.perf_counter()
            model = build_model(spec)
            cold = time.perf_counter() - start
            start = time.perf_counter()
            cached = build_model(spec)
            warm = time.perf_counter() - start
            assert cached.from_cache and not model.from_cache
            start = time.perf_counter()
            interval_functions(cached)
            code = time.perf_counter() - start
            rows.append((name, len(model.states), cold, model.build_seconds, warm, code))
            print(f"{name:14s} states {len(model.states):2d}  cold {cold:6.1f} s "
                  f"(Kane {model.build_seconds:5.1f} s)  cached {warm:5.2f} s  code "
                  f"{code:5.1f} s", flush=True)
    lines = [
        "# Model build times", "",
        f"{date.today()}, {platform.processor() or platform.machine()}, {os.cpu_count()} "
        f"cores, Python {sys.version.split()[0]}, sympy {version('sympy')}, symbrim "
        f"{version('symbrim')}.", "",
        "`.venv/bin/python benchmarks/model_build.py`: each model built with an empty cache "
        "(symbrim assembly + Kane's equations + pickle), then loaded from the cache; then its "
        "exact-Hessian interval functions translated, generated as C and compiled quick "
        "(-O0, the three files side by side). Cold build = cold + code.", "",
        "| model | states | cold [s] | of which equations [s] | cached [s] | code + quick "
        "compile [s] | cold build [s] |",
        "|---|---|---|---|---|---|---|",
        *(f"| {n} | {s} | {c:.1f} | {k:.1f} | {w:.2f} | {g:.1f} | {c + g:.1f} |"
          for n, s, c, k, w, g in rows),
        "",
    ]
    Path(__file__).with_name("model_build.md").write_text("\n".join(lines))


if __name__ == "__main__":
    main()
