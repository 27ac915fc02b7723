"""Command-line experiments, the top layer: Table I's reproduction (:mod:`experiments.table1`),
the closed-loop studies (:mod:`experiments.closed_loop`), the exploitability search
(:mod:`experiments.exploit`) and figures (:mod:`experiments.figures`). They read the layers
below (``pe_env`` <- ``baselines`` <- ``training``); nothing below imports them."""
