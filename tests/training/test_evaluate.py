"""The evaluation command (:mod:`training.evaluate`): a tiny run's model against the registered
policies, and its settings refused."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines.straight_line import straight_line_value
from baselines.truth import game_value
from tests._common import DEFAULT_GAME
from training import evaluate


def test_evaluate_command(tiny_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "eval"
    rc = evaluate.main(
        ["--pairs", f"{tiny_run / 'final.zip'}:paper_open_loop", "guidance:paper_open_loop",
         "--n-states", "4", "--max-time", "10", "--out", str(out)]
    )  # fmt: skip
    assert rc == 0
    table = (out / "results.md").read_text()
    assert (
        "| pursuer/final | paper_open_loop | 0.2 |" in table
        and "| guidance | paper_open_loop |" in table
    )
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    states = evaluate.evaluation_states(4, evaluate.EVAL_SEED, DEFAULT_GAME)
    guidance = [r for r in rows if r["pursuer"] == "guidance"]
    truth = game_value(states, DEFAULT_GAME)
    exact = straight_line_value(states, DEFAULT_GAME).capture_time  # V_r: the exact straight line
    np.testing.assert_allclose([float(r["V_r"]) for r in guidance], exact)
    np.testing.assert_allclose(truth.straight_line, exact)
    np.testing.assert_allclose([float(r["W"]) for r in guidance], truth.value)
    for r in guidance:
        assert float(r["ratio"]) == pytest.approx(float(r["T"]) / float(r["V_r"]))
        assert float(r["ratio_W"]) == pytest.approx(float(r["T"]) / float(r["W"]))
    assert (out / "ratio_hist.png").stat().st_size > 0 and (
        out / "trajectories.png"
    ).stat().st_size > 0
    # the pairs ran in two worker processes (the default); one process gives the same file
    serial = tmp_path / "serial"
    rc = evaluate.main(
        ["--pairs", f"{tiny_run / 'final.zip'}:paper_open_loop", "guidance:paper_open_loop",
         "--n-states", "4", "--max-time", "10", "--out", str(serial), "--workers", "1",
         "--no-plots"]
    )  # fmt: skip
    assert rc == 0
    assert (serial / "results.csv").read_text() == (out / "results.csv").read_text()
    # batches of 2 states shared by the workers: merged in order; the guidance games (row by row
    # in NumPy) are the same to the bit as in one batch
    monkeypatch.setattr(evaluate, "CHUNK", 2)
    split = [tmp_path / f"split{k}" for k in (1, 2)]
    for workers, where in zip((1, 2), split, strict=True):
        rc = evaluate.main(
            ["--pairs", f"{tiny_run / 'final.zip'}:paper_open_loop", "guidance:paper_open_loop",
             "--n-states", "4", "--max-time", "10", "--out", str(where), "--workers",
             str(workers), "--no-plots"]
        )  # fmt: skip
        assert rc == 0
    assert (split[0] / "results.csv").read_text() == (split[1] / "results.csv").read_text()
    with open(split[1] / "results.csv") as f:
        chunked = [r for r in csv.DictReader(f) if r["pursuer"] == "guidance"]
    assert chunked == guidance


@pytest.mark.parametrize(
    "argv",
    [
        ["--n-states", "0"],
        ["--n-states", "-3"],
        ["--dt", "0"],
    ],
)
def test_evaluate_refuses_bad_settings(argv: list[str], tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="must"):
        evaluate.main(["--pairs", "guidance:straight", "--out", str(tmp_path), *argv])


def test_crossplay_table_gives_both_ratios_and_the_capture_rate() -> None:
    from training.common import BatchResult

    def pair(pursuer: str, evader: str, times: list[float]) -> evaluate.PairResult:
        t = np.array(times)
        return evaluate.PairResult(
            pursuer, evader, 0.2, BatchResult(np.zeros((len(t), 6)), t),
            values=np.full(len(t), 2.0), max_time=10.0, scenarios={"I": 1.0, "II": 1.0},
            seconds=0.0, feedback=np.full(len(t), 4.0),
        )  # fmt: skip

    table = evaluate.crossplay_table(
        [pair("a", "x", [2.0, 3.0, np.inf, 3.0]), pair("b", "x", [np.inf, np.inf])]
    )
    # a vs x: T/V_r mean (1 + 1.5 + 1.5) / 3, T/W half of it, 3 of 4 captured; b: none captured
    assert "| a | 1.333 / 0.667 (75%) |" in table
    assert "| b | ∞ / ∞ (0%) |" in table
