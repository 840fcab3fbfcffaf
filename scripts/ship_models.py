"""Derive the named models and write them to the package (src/nohands/model/shipped/).

Run: ``.venv/bin/python scripts/ship_models.py`` after any change to what a model's cache key
covers (the model modules, the components, the SymPy or symbrim version); the test suite
fails until the shipped files match the keys. Files of other keys are removed.
"""
from __future__ import annotations

import lzma
import pickle
import sys
import time

from nohands.config import MODEL_NAMES, ModelSpec, parse_model
from nohands.files import atomic_write
from nohands.model.build import SHIPPED, build_model, model_cache_key


def main() -> int:
    SHIPPED.mkdir(exist_ok=True)
    wanted = set()
    for name in MODEL_NAMES:
        spec = ModelSpec(rider=parse_model(name))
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
        print(f"removed {stale} (no named model has this key)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
