"""The README and docs/usage.md: their Python snippets run as written and print the numbers their
comments give, the quickstart runs, and the opponents table is the registry's."""

from __future__ import annotations

import contextlib
import io
import re

import pytest

from tests._common import README, ROOT

USAGE = ROOT / "docs" / "usage.md"
BLOCKS = [
    (path, code)
    for path in (README, USAGE)
    for code in re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)
]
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
    assert sum(path == README for path, _ in BLOCKS) >= 4
    assert sum(path == USAGE for path, _ in BLOCKS) >= 2


@pytest.mark.parametrize(
    ("path", "code"), BLOCKS, ids=[f"{p.stem}{i}" for i, (p, _) in enumerate(BLOCKS)]
)
def test_readme_snippet_runs_and_prints_what_it_says(path, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # videos and files land here
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(path), "exec"), {"__name__": "__readme__"})
    printed = out.getvalue().splitlines()
    claims = _claims(code)
    assert len(printed) == len(claims)
    for claim, line in zip(claims, printed, strict=True):
        if claim:
            decimals = len(claim.split(".")[1])
            value = float(NUMBER.findall(line)[0])
            assert round(value, decimals) == pytest.approx(float(claim), abs=0.6 * 10**-decimals)


def test_readme_quickstart_runs(readme_text):
    """The README's quickstart code blocks run as printed."""
    quickstart = readme_text.split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", quickstart, flags=re.S)
    assert len(blocks) >= 2
    namespace: dict = {}
    for block in blocks:
        exec(block, namespace)
    assert namespace["infos"]["pursuer"]["capture_time"] is not None


def test_the_opponent_tables_list_every_registered_name(readme_text):
    import baselines.opponents
    import pe_env

    # the README's table is the generated one
    assert baselines.opponents.markdown_table() in readme_text
    for name in pe_env.registered_opponents():
        assert f'``"{name}"``' in baselines.opponents.__doc__, name
        assert f'| `"{name}"` |' in readme_text, name
        assert name in baselines.opponents.DESCRIPTIONS, name
