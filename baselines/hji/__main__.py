"""``python -m baselines.hji``: see :mod:`baselines.hji.cli`."""

from baselines.hji.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
