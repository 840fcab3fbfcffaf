"""The lazily exported public API: every name resolves to its documented object, every time.

Fault 2 of the issue "Users and faults": ``nohands.stability`` worked once per process, then
the submodule of that name shadowed the function ('module' object is not callable). Each
check runs in a fresh interpreter, since the fault needed a first access to appear.
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap

import nohands


def _documented() -> dict[str, list[str]]:
    """Name to its modules, from the package docstring (``name``, ... then ``(module, ...)``)."""
    found = {}
    for names, modules in re.findall(r"^((?:``\w+``(?:, )?)+)\n    [^\n]*?\(([^)]*)\)",
                                     nohands.__doc__, flags=re.M):
        for name in re.findall(r"``(\w+)``", names):
            found[name] = re.findall(r"``([\w.]+)``", modules)
    return found


def _run(code: str) -> dict:
    result = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_every_name_is_documented():
    assert set(nohands.__all__) <= set(_documented()), set(nohands.__all__) - set(_documented())


def test_names_resolve_to_the_documented_objects_twice():
    report = _run(f"""
        import importlib, json
        import nohands
        documented = {_documented()!r}
        out = {{}}
        for name in nohands.__all__:
            first, second = getattr(nohands, name), getattr(nohands, name)
            homes = [importlib.import_module(m) for m in documented[name]]
            expected = next(getattr(m, name) for m in homes if hasattr(m, name))
            out[name] = [first is expected, second is expected,
                         type(second).__name__ != "module", callable(second)]
        print(json.dumps(out))
    """)
    assert set(report) == set(nohands.__all__)
    bad = {name: flags for name, flags in report.items() if not all(flags)}
    assert not bad, bad


def test_stability_callable_twice(data_path):
    report = _run("""
        import json
        import nohands
        nohands.stability
        kind = type(nohands.stability).__name__
        runs = [nohands.stability(rider=None, speeds=[2.0, 6.0]) for _ in range(2)]  # smallest
        import nohands.analysis.stability  # importing the submodule must not shadow it either
        after = type(nohands.stability).__name__
        print(json.dumps({"kind": kind, "after": after,
                          "same": bool((runs[0].eigenvalues == runs[1].eigenvalues).all())}))
    """)
    assert report == {"kind": "function", "after": "function", "same": True}
