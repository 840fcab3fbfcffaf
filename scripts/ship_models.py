"""Derive the shipped models and write them to the package (src/nohands/model/shipped/):
the named models, their crosswind variants (the wind at the saddle) and the bicycle alone
(hands-free and with a steer torque).

Run: ``.venv/bin/python scripts/ship_models.py`` after any change to what a model's cache key
covers (the model modules, the components, the SymPy or symbrim version); the test suite
fails until the shipped files match the keys. Files of other keys are removed.
"""
from __future__ import annotations

import argparse
import lzma
import pickle
import sys
import time

from nohands.config import MODEL_NAMES, ModelSpec, parse_model
from nohands.files import atomic_write
from nohands.model.build import SHIPPED, build_model, model_cache_key
from nohands.spec import run_spec


def shipped_specs() -> dict[str, ModelSpec]:
    """The model specs shipped, by a name for the messages."""
    specs = {name: ModelSpec(rider=parse_model(name)) for name in MODEL_NAMES}
    for name in MODEL_NAMES:
        if parse_model(name).joints != ("weld", "weld", "weld"):  # the rigid rider has no input
            specs[f"{name} crosswind"] = run_spec(model=name, task="crosswind",
                                                  speed=5.0).model
    specs["bicycle"] = ModelSpec(rider=None)
    specs["bicycle with steer torque"] = ModelSpec(rider=None, steer_torque=True)
    return specs


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.error = lambda message: parser.exit(2, f"ship_models: error: {message}\n")
    parser.parse_args(argv)  # no options: anything given is an error, not ignored
    try:
        return _ship()
    except OSError as exc:  # a folder that cannot be written (not a closed pipe)
        if exc.filename is None:
            raise
        print(f"ship_models: error: cannot write {SHIPPED}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1


def _ship() -> int:
    SHIPPED.mkdir(exist_ok=True)
    wanted = set()
    for name, spec in shipped_specs().items():
        target = SHIPPED / f"{model_cache_key(spec)}.pkl.xz"
        wanted.add(target.name)
        if target.is_file():
            print(f"{name}: current ({target.name})")
            continue
        start = time.perf_counter()
        data = pickle.dumps(build_model(spec, cache=False), protocol=pickle.HIGHEST_PROTOCOL)
        atomic_write(target, lzma.compress(data, preset=9 | lzma.PRESET_EXTREME))
        print(f"{name}: derived in {time.perf_counter() - start:.1f} s, "
              f"{target.stat().st_size / 1e3:.0f} kB ({target.name})")
    for stale in set(p.name for p in SHIPPED.glob("*.pkl.xz")) - wanted:
        (SHIPPED / stale).unlink()
        print(f"removed {stale} (no shipped model has this key)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
