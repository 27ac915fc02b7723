"""The README's Python snippets run as written, and print the numbers their comments give."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

README = Path(__file__).parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
NUMBER = re.compile(r"-?\d+\.\d+")


def _claims(code: str) -> list[str]:
    """The number in the comment of each ``print(...)  # <number>`` line, in order."""
    claims = []
    for line in code.splitlines():
        if line.lstrip().startswith("print(") and "#" in line:
            found = NUMBER.findall(line.split("#", 1)[1])
            claims.append(found[0] if found else "")
    return claims


def test_the_readme_has_snippets():
    assert len(BLOCKS) >= 4


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_snippet_runs_and_prints_what_it_says(code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # videos and files land here
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})
    printed = out.getvalue().splitlines()
    claims = _claims(code)
    assert len(printed) == len(claims)
    for claim, line in zip(claims, printed, strict=True):
        if claim:
            decimals = len(claim.split(".")[1])
            value = float(NUMBER.findall(line)[0])
            assert round(value, decimals) == pytest.approx(float(claim), abs=0.6 * 10**-decimals)
