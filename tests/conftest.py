"""Shared fixtures: the data tree (fetched by scripts/bootstrap) and built models."""
from __future__ import annotations

import pytest

from nohands.config import ModelSpec, parse_model
from nohands.data import require_data
from nohands.model import build_model


@pytest.fixture(scope="session")
def data_path():
    """The BicycleParameters data tree; the tests need it (run scripts/bootstrap)."""
    return require_data()


@pytest.fixture(scope="session")
def models():
    """Built models by name (``bicycle`` for no rider), built once per session."""
    cache: dict[str, object] = {}

    def get(name: str):
        if name not in cache:
            spec = ModelSpec(rider=None) if name == "bicycle" else ModelSpec(
                rider=parse_model(name))
            cache[name] = build_model(spec)
        return cache[name]

    return get
