"""Symbolic bicycle-rider models built from symbrim components.

``Model`` and ``build_model`` load on first use, so a submodule without SymPy (``joints``)
imports without it (docs/architecture.md, the warm start).
"""
__all__ = ["Model", "build_model"]


def __getattr__(name: str):
    if name in __all__:
        from nohands.model import build
        return getattr(build, name)
    raise AttributeError(f"module 'nohands.model' has no attribute {name!r}")
