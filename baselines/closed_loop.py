"""Deprecated alias of :mod:`experiments.closed_loop`, kept for one release.

The command-line experiments moved to their own layer: ``python -m experiments.closed_loop``.
"""

import importlib
import warnings

warnings.warn(
    "baselines.closed_loop moved to experiments.closed_loop; this alias goes in the next release",
    DeprecationWarning,
    stacklevel=2,
)
_module = importlib.import_module("experiments.closed_loop")
globals().update({k: v for k, v in vars(_module).items() if not k.startswith("__")})

if __name__ == "__main__":
    raise SystemExit(_module.main())
