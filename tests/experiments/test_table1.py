"""The table and exploit commands (:mod:`experiments.table1`, :mod:`baselines.exploit`) refuse bad
settings."""

from __future__ import annotations

import pytest


def test_table1_and_exploit_refuse_bad_settings() -> None:
    from experiments import exploit, table1

    with pytest.raises(SystemExit, match="--dt"):
        table1.main(["--dt", "0"])
    with pytest.raises(SystemExit, match="--random"):
        exploit.main(["--pursuer", "paper_replanned", "--random", "-1"])
