"""numba's disk cache of the compiled kernels, kept in step with their sources as a whole.

numba keys a cached kernel on the stamp of the one file that defines it. A kernel that calls a
kernel of another module carries that kernel's machine code in its own cache entry, and keeps
it after the other module changes (a known limitation of numba's cache,
github.com/numba/numba/issues/1833): after an edit, or a ``git pull`` into an
editable install, the solver could run stale code without a sign. :func:`refresh` closes the
gap: it hashes the sources of every kernel module of this package and the project modules they
import (their constants are compiled in as well), and where the hash differs from the one
recorded beside a cache, it removes that directory's cache entries of those modules, which then
compile again on first use. It runs once per process, before the first kernel is loaded (on
import of :mod:`baselines.numerics`, which every cross-module kernel imports).
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Iterable
from pathlib import Path

STAMP_NAME = "kernel-sources.sha256"
_PACKAGE = Path(__file__).resolve().parent
_PROJECT = {"baselines": _PACKAGE, "pe_env": _PACKAGE.parent / "pe_env"}
_refreshed = False


def _module_file(name: str, roots: dict[str, Path]) -> Path | None:
    """The source file of the project module ``name`` (``None`` outside the project)."""
    head, *rest = name.split(".")
    if head not in roots:
        return None
    base = roots[head].joinpath(*rest)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path.resolve()
    return None


_FROM = re.compile(rb"^[ \t]*from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.MULTILINE)
_IMPORT = re.compile(rb"^[ \t]*import[ \t]+([\w.]+)", re.MULTILINE)


def _imports(source: bytes, roots: dict[str, Path]) -> set[Path]:
    """The project files a source imports (absolute imports; a name imported from a package
    counts as its submodule where one exists, else as the package)."""
    found: set[Path] = set()
    for match in _IMPORT.finditer(source):
        found.add(_module_file(match[1].decode(), roots))
    for match in _FROM.finditer(source):
        module = match[1].decode()
        names = re.sub(r"#[^\n]*", "", match[2].decode()).strip().strip("()")
        for item in names.split(","):
            name = item.split(" as ")[0].strip()
            if name:
                found.add(_module_file(f"{module}.{name}", roots) or _module_file(module, roots))
    found.discard(None)
    return found


# A decorator that compiles the function under it.
_KERNEL = re.compile(rb"^@(?:nb\.|numba\.)?(?:njit|jit|vectorize|guvectorize)\b", re.MULTILINE)


def kernel_sources(package: Path = _PACKAGE, roots: dict[str, Path] | None = None) -> list[Path]:
    """The package's files that define compiled kernels and the project files they import
    (whose names a kernel may call or read as a compiled-in constant)."""
    roots = _PROJECT if roots is None else roots
    files: set[Path] = set()
    for path in sorted(package.rglob("*.py")):
        source = path.read_bytes()
        if _KERNEL.search(source):
            files |= {path.resolve(), *_imports(source, roots)}
    return sorted(files)


def digest(files: Iterable[Path]) -> str:
    """SHA-256 of the files' names and contents."""
    h = hashlib.sha256()
    for path in files:
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def cache_dir(path: Path) -> Path:
    """Where numba caches the kernels of the source file ``path``, by its own locators:
    ``NUMBA_CACHE_DIR`` where it is set, else the ``__pycache__`` beside the file, else the
    user-wide cache."""
    try:
        from numba.core.caching import CacheImpl

        namespace: dict = {}
        exec(compile("def _probe():\n    pass\n", str(path), "exec"), namespace)
        return Path(CacheImpl(namespace["_probe"]).locator.get_cache_path())
    except Exception:  # numba's internals moved: its default place
        return path.parent / "__pycache__"


def clear_stale(files: list[Path], locate=cache_dir) -> list[Path]:
    """Remove the cache entries of ``files`` from every cache directory whose recorded hash is
    not that of ``files`` now, and record it there. Returns the entries removed."""
    key = digest(files)
    by_dir: dict[Path, list[Path]] = {}
    where: dict[Path, Path] = {}  # numba places a file's cache by its directory alone
    for path in files:
        if path.parent not in where:
            where[path.parent] = locate(path)
        by_dir.setdefault(where[path.parent], []).append(path)
    removed: list[Path] = []
    for directory, sources in by_dir.items():
        stamp = directory / STAMP_NAME
        try:
            if stamp.read_text() == key:
                continue
        except OSError:
            pass
        for source in sources:
            for pattern in (f"{source.stem}.*.nbi", f"{source.stem}.*.nbc"):
                for entry in directory.glob(pattern):
                    try:
                        entry.unlink()
                        removed.append(entry)
                    except OSError:
                        pass
        try:
            directory.mkdir(parents=True, exist_ok=True)
            tmp = directory / f"{STAMP_NAME}.{os.getpid()}"
            tmp.write_text(key)
            os.replace(tmp, stamp)
        except OSError:  # a read-only cache: numba cannot write there either
            pass
    return removed


def refresh() -> None:
    """:func:`clear_stale` for this package's kernels, once per process."""
    global _refreshed
    if _refreshed:
        return
    _refreshed = True
    if os.environ.get("NUMBA_DISABLE_JIT") == "1":
        return
    clear_stale(kernel_sources())
