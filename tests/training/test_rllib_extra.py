"""Without the ``rllib`` extra, the RLlib entry points say so (the default install)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from pe_env import GameParams
from tests._common import ROOT
from training.common import make_opponent

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("ray") is not None, reason="Ray is installed here"
)


def test_the_rllib_command_says_the_extra_is_missing(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "training.rllib", "--run-dir", str(tmp_path / "run")],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert out.returncode != 0
    assert "rllib extra" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "run").exists()


def test_an_rllib_checkpoint_as_opponent_says_the_extra_is_missing(tmp_path):
    (tmp_path / "pe_env.json").write_text("{}")
    with pytest.raises(ImportError, match="rllib extra"):
        make_opponent(f"rllib:{tmp_path}", "pursuer", GameParams(), 0.01)
    with pytest.raises(ImportError, match="rllib extra"):
        make_opponent(str(tmp_path), "evader", GameParams(), 0.01)
