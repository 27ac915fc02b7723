"""The kernels' disk cache follows their sources as a whole (baselines._jit_cache)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from baselines import _jit_cache

OUTER = """
from numba import njit

from kpkg.inner import SCALE, inner


@njit(cache=True)
def outer(x):
    return inner(x) * SCALE
"""

INNER = """
from numba import njit

from kpkg.consts import OFFSET

SCALE = {scale}


@njit(cache=True)
def inner(x):
    return x + OFFSET
"""

RUN = """
import sys
from pathlib import Path

from baselines import _jit_cache

root = Path(sys.argv[1])
_jit_cache.clear_stale(_jit_cache.kernel_sources(root / "kpkg", {"kpkg": root / "kpkg"}))
from kpkg.outer import outer  # noqa: E402

print(outer(1.0))
"""


def _package(tmp_path: Path, scale: int, offset: int) -> None:
    pkg = tmp_path / "kpkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "outer.py").write_text(OUTER)
    (pkg / "inner.py").write_text(INNER.format(scale=scale))
    (pkg / "consts.py").write_text(f"OFFSET = {offset}\n")
    (pkg / "unrelated.py").write_text("X = 1\n")


def _run(tmp_path: Path) -> float:
    """``outer(1.0)`` in a fresh process that checks the cache first."""
    script = tmp_path / "run.py"
    script.write_text(RUN)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run(
        [sys.executable, str(script), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return float(out.stdout.split()[-1])


def test_kernel_sources_are_the_kernels_and_what_they_import(tmp_path):
    _package(tmp_path, 2, 10)
    files = _jit_cache.kernel_sources(tmp_path / "kpkg", {"kpkg": tmp_path / "kpkg"})
    assert [f.name for f in files] == ["consts.py", "inner.py", "outer.py"]
    # the package's own: the solver's modules, their constants, not the Python-only modules
    names = {f"{f.parent.name}/{f.name}" for f in _jit_cache.kernel_sources()}
    assert {"nash/_tiers.py", "nash/_constants.py", "baselines/numerics.py"} <= names
    assert "baselines/policies.py" not in names


def test_a_change_in_an_imported_module_recompiles_its_callers(tmp_path):
    _package(tmp_path, 2, 10)
    assert _run(tmp_path) == 22.0  # (1 + 10) * 2
    assert any((tmp_path / "kpkg" / "__pycache__").glob("outer.*.nbi"))
    # a constant of a module without kernels, then a kernel of another module: outer's own
    # file is untouched (numba would load its entry), which holds both as they were compiled
    (tmp_path / "kpkg" / "consts.py").write_text("OFFSET = 20\n")
    assert _run(tmp_path) == 42.0
    (tmp_path / "kpkg" / "inner.py").write_text(INNER.format(scale=3))
    assert _run(tmp_path) == 63.0
    # an unrelated file leaves the cache alone, and the guarded run loads it
    stamp = (tmp_path / "kpkg" / "__pycache__" / _jit_cache.STAMP_NAME).read_text()
    (tmp_path / "kpkg" / "unrelated.py").write_text("X = 2\n")
    files = _jit_cache.kernel_sources(tmp_path / "kpkg", {"kpkg": tmp_path / "kpkg"})
    assert _jit_cache.clear_stale(files) == []
    assert (tmp_path / "kpkg" / "__pycache__" / _jit_cache.STAMP_NAME).read_text() == stamp


def test_clear_stale_removes_only_the_sources_entries(tmp_path):
    src = tmp_path / "src"
    cache = tmp_path / "cache"
    src.mkdir()
    (src / "a.py").write_text("A = 1\n")
    (src / "b.py").write_text("B = 1\n")
    cache.mkdir()
    for name in ("a.f-3.py311.nbi", "a.f-3.py311.1.nbc", "b.g-1.py311.nbi", "other.h-1.py311.nbi"):
        (cache / name).write_text("")
    files = [src / "a.py", src / "b.py"]
    removed = _jit_cache.clear_stale(files, locate=lambda path: cache)
    assert sorted(p.name for p in removed) == [
        "a.f-3.py311.1.nbc",
        "a.f-3.py311.nbi",
        "b.g-1.py311.nbi",
    ]
    assert sorted(p.name for p in cache.iterdir()) == [_jit_cache.STAMP_NAME, "other.h-1.py311.nbi"]
    (cache / "a.f-3.py311.nbi").write_text("")
    assert _jit_cache.clear_stale(files, locate=lambda path: cache) == []  # same sources
    (src / "b.py").write_text("B = 2\n")
    assert [p.name for p in _jit_cache.clear_stale(files, locate=lambda path: cache)] == [
        "a.f-3.py311.nbi"
    ]
    # a cache directory that does not exist yet gets the stamp (numba fills it later)
    fresh = tmp_path / "fresh" / "deep"
    assert _jit_cache.clear_stale(files, locate=lambda path: fresh) == []
    assert (fresh / _jit_cache.STAMP_NAME).read_text() == _jit_cache.digest(files)
