"""Settings and fixtures for the whole suite (the shared constants are in ``tests/_common.py``)."""

from __future__ import annotations

import os

import pytest

from pe_env.params import GameParams

# The render tests and Gymnasium's check_env make the envs in "human" mode: no display needed.
os.environ["SDL_VIDEODRIVER"] = "dummy"


@pytest.fixture
def readme_text() -> str:
    """The README's text."""
    from tests._common import README

    return README.read_text(encoding="utf-8")


@pytest.fixture
def default_game() -> GameParams:
    """The default game (Scenario II's bounds, capture radius 0.2), for tests that take it as an
    argument."""
    return GameParams()
