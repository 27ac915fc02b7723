"""``python -m baselines.nash --compile``: compile the solver's kernels ahead of first use."""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--compile", action="store_true", help="compile (or load) every kernel")
    args = ap.parse_args(argv)
    if not args.compile:
        ap.print_help()
        return
    from baselines.nash import intercept_time, solve, time_to_cap_along
    from pe_env.params import GameParams

    start = time.perf_counter()
    x = np.array([[0.0, 0.0, 0.0, 1.0, 5.0, 5.0], [0.0, 0.0, 1.0, 0.0, 1.0, 1.0]])
    for radius in (0.0, 0.2):
        params = GameParams(capture_radius=radius)
        solve(x, params)
        intercept_time(x, 0.3, params)
    time_to_cap_along(x[:, 2:4], 0.1, GameParams())
    print(f"baselines.nash kernels ready in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
