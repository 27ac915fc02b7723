"""The layers point down only: ``pe_env`` <- ``baselines`` <- ``training`` <- ``experiments``.

Every module of a layer is read (imports at any depth, ``importlib.import_module`` of a literal
and ``"module:attr"`` strings, which the opponent registry imports) and may name only its own
layer and those below. The upper layers reach the env layer's registry through the
``pe_env.opponents`` entry points, which ``pyproject.toml`` declares. The only exceptions are
the one-release aliases of modules that moved up (:data:`ALIASES`): each is a few lines that
warn and forward.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("pe_env", "baselines", "training", "experiments")
FACTORY = re.compile(r"^(pe_env|baselines|training|experiments)(\.\w+)*:\w+$")
ALIASES = {"baselines/table1.py": "experiments", "baselines/closed_loop.py": "experiments"}
"""Deprecated modules kept for one release, and the layer they forward to."""


def _named_packages(path: Path) -> set[tuple[str, int]]:
    """The top-level packages of this project that ``path`` names, with the line."""
    names: set[tuple[str, int]] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update((alias.name.split(".")[0], node.lineno) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add((node.module.split(".")[0], node.lineno))
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add((node.args[0].value.split(".")[0], node.lineno))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if FACTORY.match(node.value):
                names.add((node.value.split(".")[0].split(":")[0], node.lineno))
    return {(name, line) for name, line in names if name in LAYERS}


def _modules(layer: str) -> list[Path]:
    return sorted((ROOT / layer).rglob("*.py"))


@pytest.mark.parametrize("layer", LAYERS)
def test_a_layer_names_no_layer_above_it(layer):
    above = set(LAYERS[LAYERS.index(layer) + 1 :])
    upward = [
        f"{path.relative_to(ROOT)}:{line} names {name}"
        for path in _modules(layer)
        for name, line in sorted(_named_packages(path))
        if name in above and ALIASES.get(str(path.relative_to(ROOT))) != name
    ]
    assert _modules(layer), layer
    assert not upward, "\n".join(upward)


def test_the_reader_sees_an_upward_import(tmp_path):
    """The check can fail: a lazy import inside a function, an import_module of a literal and
    a registry string are all seen."""
    source = tmp_path / "m.py"
    source.write_text(
        "import importlib\n"
        "def f():\n"
        "    from training.common import PPOPolicy\n"
        "    importlib.import_module('baselines.nash')\n"
        "OPPONENT = 'baselines.policies:NashPursuer'\n"
    )
    assert {name for name, _ in _named_packages(source)} == {"training", "baselines"}


def test_the_upper_layers_register_their_opponents_through_entry_points():
    import importlib.metadata

    import pe_env

    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    plugins = declared["pe_env.opponents"]
    assert set(plugins) == {"baselines", "training"}
    installed = {e.name: e.value for e in importlib.metadata.entry_points(group="pe_env.opponents")}
    assert installed == plugins  # the installed metadata is this pyproject's
    assert "expert" in pe_env.registered_opponents()
    assert {"ppo", "rllib"} <= set(pe_env.policy.registered_opponent_schemes())


@pytest.mark.parametrize("alias", sorted(ALIASES))
def test_an_alias_only_warns_and_forwards(alias):
    text = (ROOT / alias).read_text()
    assert "DeprecationWarning" in text and len(text.splitlines()) <= 20
    module = alias.removesuffix(".py").replace("/", ".")
    with pytest.warns(DeprecationWarning, match="moved to experiments"):
        forwarded = importlib.reload(importlib.import_module(module))
    assert callable(forwarded.main)


def _private_imports_of(source: str, module: str, is_package: bool = False) -> list[str]:
    """The ``module.name`` of each ``from module import _name`` in ``source`` (the code of
    ``module``) that takes a private name of another module; a package's own private
    submodules (``from baselines.nash import _tiers`` inside ``baselines.nash``) are its own."""
    package = module if is_package else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module):
            continue
        if node.module.split(".")[0] not in LAYERS:
            continue
        for alias in node.names:
            if not alias.name.startswith("_") or alias.name.startswith("__"):
                continue
            submodule = ROOT.joinpath(*node.module.split("."), f"{alias.name}.py").is_file()
            if not (submodule and node.module == package):
                found.append(f"{node.module}.{alias.name}")
    return found


def test_no_private_name_is_imported_from_another_module():
    found = []
    for layer in LAYERS:
        for path in _modules(layer):
            parts = path.relative_to(ROOT).with_suffix("").parts
            is_package = parts[-1] == "__init__"
            module = ".".join(parts[:-1] if is_package else parts)
            hits = _private_imports_of(path.read_text(), module, is_package)
            found += [f"{path.relative_to(ROOT)}: {hit}" for hit in hits]
    assert not found, "\n".join(found)
    # the check can fail, and a package's own private submodules pass
    probe = "from pe_env.dynamics import _step\nfrom baselines.nash import _tiers\n"
    assert _private_imports_of(probe, "pe_env.core") == [
        "pe_env.dynamics._step",
        "baselines.nash._tiers",
    ]
    assert _private_imports_of(probe, "baselines.nash", is_package=True) == [
        "pe_env.dynamics._step"
    ]
