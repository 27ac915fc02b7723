"""Deprecated alias of :mod:`experiments.table1`, kept for one release.

The command-line experiments moved to their own layer: ``python -m experiments.table1``.
"""

import importlib
import warnings

warnings.warn(
    "baselines.table1 moved to experiments.table1; this alias goes in the next release",
    DeprecationWarning,
    stacklevel=2,
)
_module = importlib.import_module("experiments.table1")
globals().update({k: v for k, v in vars(_module).items() if not k.startswith("__")})

if __name__ == "__main__":
    raise SystemExit(_module.main())
