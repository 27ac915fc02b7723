"""The tiny training run shared by the tests of :mod:`training` (trained once per session)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.training._tiny import TINY


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("stable_baselines3")
    from training import train

    run_dir = tmp_path_factory.mktemp("run") / "pursuer"
    rc = train.main(
        [
            "--role",
            "pursuer",
            "--seed",
            "3",
            "--run-dir",
            str(run_dir),
            "--no-progress",
            "--set",
            *TINY[:4],
            "--set",  # repeated: both groups apply (test_tiny_run_writes_everything checks)
            *TINY[4:],
        ]
    )
    assert rc == 0
    return run_dir
