"""The baselines' opponents, registered with :mod:`pe_env.policy` through the
``pe_env.opponents`` entry point (``pyproject.toml``): the env layer names none of them.

=============================  ===============================  ==============================
name                           pursuer                          evader
=============================  ===============================  ==============================
``"random"``                   ``pe_env.policy.RandomPolicy``   ``pe_env.policy.RandomPolicy``
``"straight"``                 ``pe_env.policy.StraightPolicy`` ``pe_env.policy.StraightPolicy``
``"nash"``                     ``NashPursuer``                  ``NashEvader``
``"nash_open_loop"``           ``NashPursuerOpenLoop``          ``NashEvaderOpenLoop``
``"pure_pursuit"``             ``PurePursuit``                  --
``"pure_evasion"``             --                               ``PureEvasion``
``"side_step"``                --                               ``SideStepEvader``
``"guidance"``                 ``InterceptGuidance``            --
``"intercept"``                ``LineInterceptPursuer``         ``StraightLineEvader``
``"straight_line_open_loop"``  ``StraightLinePursuerOpenLoop``  ``StraightLineEvaderOpenLoop``
``"nash_paper"``               ``PaperNashPursuer``             ``NashEvader``
``"nash_governed"``            ``GovernedNashPursuer``          --
``"hji"``                      ``HJIPursuer``                   ``HJIEvader``
``"expert"``                   ``ExpertPursuer``                ``ExpertEvader``
=============================  ===============================  ==============================

``"random"`` and ``"straight"`` are the env layer's own. ``"nash_paper_open_loop"`` is an alias
of ``"nash_open_loop"``. The classes are ``"baselines.<module>:<class>"`` strings, imported the
first time they are used, so registering imports none of the solvers.
"""

from __future__ import annotations

from pe_env.policy import register_opponent

__all__ = ["OPPONENTS", "register"]

OPPONENTS: dict[str, tuple[str | None, str | None]] = {
    "nash": ("baselines.policies:NashPursuer", "baselines.policies:NashEvader"),
    "nash_open_loop": (
        "baselines.policies:NashPursuerOpenLoop",
        "baselines.policies:NashEvaderOpenLoop",
    ),
    "nash_paper": ("baselines.policies:PaperNashPursuer", "baselines.policies:NashEvader"),
    "nash_governed": ("baselines.policies:GovernedNashPursuer", None),
    "nash_paper_open_loop": (
        "baselines.policies:NashPursuerOpenLoop",
        "baselines.policies:NashEvaderOpenLoop",
    ),
    "pure_pursuit": ("baselines.policies:PurePursuit", None),
    "pure_evasion": (None, "baselines.policies:PureEvasion"),
    "side_step": (None, "baselines.policies:SideStepEvader"),
    "guidance": ("baselines.guidance:InterceptGuidance", None),
    "intercept": (
        "baselines.line_policies:LineInterceptPursuer",
        "baselines.line_policies:StraightLineEvader",
    ),
    "straight_line_open_loop": (
        "baselines.line_policies:StraightLinePursuerOpenLoop",
        "baselines.line_policies:StraightLineEvaderOpenLoop",
    ),
    "hji": ("baselines.hji:HJIPursuer", "baselines.hji:HJIEvader"),
    "expert": ("baselines.experts:ExpertPursuer", "baselines.experts:ExpertEvader"),
}
"""name -> (pursuer, evader) factory strings."""


def register() -> None:
    """Register :data:`OPPONENTS` (the ``pe_env.opponents`` entry point)."""
    for name, (pursuer, evader) in OPPONENTS.items():
        register_opponent(name, pursuer, evader)
