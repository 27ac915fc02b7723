"""The baselines' opponents, registered with :mod:`pe_env.policy` through the
``pe_env.opponents`` entry point (``pyproject.toml``): the env layer names none of them.

=============================  ===============================  ==============================
name                           pursuer                          evader
=============================  ===============================  ==============================
``"random"``                   ``pe_env.policy.RandomPolicy``   ``pe_env.policy.RandomPolicy``
``"straight"``                 ``pe_env.policy.StraightPolicy`` ``pe_env.policy.StraightPolicy``
``"expert"``                   ``ExpertPursuer``                ``ExpertEvader``
``"hji"``                      ``HJIPursuer``                   ``HJIEvader``
``"intercept"``                ``LineInterceptPursuer``         ``StraightLineEvader``
``"straight_line_open_loop"``  ``StraightLinePursuerOpenLoop``  ``StraightLineEvaderOpenLoop``
``"paper_replanned"``          ``NashPursuer``                  ``NashEvader``
``"paper_governed"``           ``GovernedNashPursuer``          --
``"paper_published"``          ``PaperNashPursuer``             ``NashEvader``
``"paper_open_loop"``          ``NashPursuerOpenLoop``          ``NashEvaderOpenLoop``
``"guidance"``                 ``InterceptGuidance``            --
``"pure_pursuit"``             ``PurePursuit``                  --
``"pure_evasion"``             --                               ``PureEvasion``
``"side_step"``                --                               ``SideStepEvader``
=============================  ===============================  ==============================

``"random"`` and ``"straight"`` are the env layer's own. The ``paper_*`` opponents play the
paper's straight-line solution (a Nash equilibrium of the paper's open-loop model, not of the
feedback game the environments play): flown open loop, re-planned as published, or re-planned
with this project's interception and capture guarantee. Their old names (``"nash"``,
``"nash_open_loop"``, ``"nash_paper"``, ``"nash_paper_open_loop"``, ``"nash_governed"``) are
deprecated aliases for one release (:data:`ALIASES`). The classes are
``"baselines.<module>:<class>"`` strings, imported the first time they are used, so registering
imports none of the solvers. :func:`markdown_table` renders the README's table of them.
"""

from __future__ import annotations

from pe_env.policy import register_opponent, register_opponent_alias, registered_opponents

__all__ = ["ALIASES", "DESCRIPTIONS", "OPPONENTS", "markdown_table", "register"]

OPPONENTS: dict[str, tuple[str | None, str | None]] = {
    "expert": ("baselines.experts:ExpertPursuer", "baselines.experts:ExpertEvader"),
    "hji": ("baselines.hji:HJIPursuer", "baselines.hji:HJIEvader"),
    "intercept": (
        "baselines.line_policies:LineInterceptPursuer",
        "baselines.line_policies:StraightLineEvader",
    ),
    "straight_line_open_loop": (
        "baselines.line_policies:StraightLinePursuerOpenLoop",
        "baselines.line_policies:StraightLineEvaderOpenLoop",
    ),
    "paper_replanned": ("baselines.policies:NashPursuer", "baselines.policies:NashEvader"),
    "paper_governed": ("baselines.policies:GovernedNashPursuer", None),
    "paper_published": ("baselines.policies:PaperNashPursuer", "baselines.policies:NashEvader"),
    "paper_open_loop": (
        "baselines.policies:NashPursuerOpenLoop",
        "baselines.policies:NashEvaderOpenLoop",
    ),
    "guidance": ("baselines.guidance:InterceptGuidance", None),
    "pure_pursuit": ("baselines.policies:PurePursuit", None),
    "pure_evasion": (None, "baselines.policies:PureEvasion"),
    "side_step": (None, "baselines.policies:SideStepEvader"),
}
"""name -> (pursuer, evader) factory strings."""

ALIASES: dict[str, str] = {
    "nash": "paper_replanned",
    "nash_open_loop": "paper_open_loop",
    "nash_paper_open_loop": "paper_open_loop",
    "nash_paper": "paper_published",
    "nash_governed": "paper_governed",
}
"""Deprecated names -> names (kept for one release)."""

DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "expert": (
        "the least exploitable we have: the HJI grid's controls where a grid serves the game "
        '(the default game), else `"paper_replanned"`',
        "same (else the paper's evader re-planned)",
    ),
    "hji": (
        "`HJIPursuer`: arg-min of the HJI grid's upper game, every step",
        "`HJIEvader`: arg-max of its lower game",
    ),
    "intercept": (
        "`LineInterceptPursuer`: the exact fastest interception of the evader's observed line, "
        "re-planned every step (the capture guarantee once the evader turns)",
        "`StraightLineEvader`: the exact best line, re-planned every step",
    ),
    "straight_line_open_loop": (
        "the exact straight-line plan made at reset, flown open loop",
        "the exact best line from reset",
    ),
    "paper_replanned": (
        "`NashPursuer`: the paper's plan, then the fastest bang-coast interception of the "
        "evader's observed course, the capture guarantee where it starts",
        "`NashEvader`: the paper's heading re-planned every step",
    ),
    "paper_governed": ("`NashPursuer` with an end-game approach-speed governor", "--"),
    "paper_published": (
        "the paper's pursuer re-planned every step, as published",
        '= `"paper_replanned"`',
    ),
    "paper_open_loop": (
        "the paper's thrust planned at reset, then followed",
        "the paper's heading planned at reset",
    ),
    "guidance": ("full speed toward the straight-line intercept point", "--"),
    "pure_pursuit": ("thrust toward the evader", "--"),
    "pure_evasion": ("--", "run along the line of sight, away"),
    "side_step": (
        "--",
        "keeps its margin over the capture guarantee (escapes below the side-step radius)",
    ),
    "straight": (
        "full thrust toward the evader's initial position",
        "full speed away from the pursuer's",
    ),
    "random": ("uniform in the unit disk (seeded by the env)", "same"),
}
"""name -> (pursuer, evader): what each plays, for :func:`markdown_table`."""


def register() -> None:
    """Register :data:`OPPONENTS` and :data:`ALIASES` (the ``pe_env.opponents`` entry point)."""
    for name, (pursuer, evader) in OPPONENTS.items():
        register_opponent(name, pursuer, evader)
    for alias, name in ALIASES.items():
        register_opponent_alias(alias, name)


def markdown_table() -> str:
    """The table of every registered opponent with a description, in this module's order, then
    any other registered name (``--`` for what is not described)."""
    names = [n for n in DESCRIPTIONS if n in registered_opponents()]
    names += [n for n in registered_opponents() if n not in DESCRIPTIONS]
    lines = ["| name | pursuer | evader |", "|---|---|---|"]
    for name in names:
        pursuer, evader = DESCRIPTIONS.get(name, ("--", "--"))
        lines.append(f'| `"{name}"` | {pursuer} | {evader} |')
    return "\n".join(lines)
