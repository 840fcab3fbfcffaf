"""Symbolic bicycle-rider models built from symbrim components."""
from nohands.model.build import Model, build_model

__all__ = ["Model", "build_model"]
