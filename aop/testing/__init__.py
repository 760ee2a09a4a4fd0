"""Test helpers for users' own agents: build and step a small system, assert within a bound of ticks.

    from aop.testing import build_system, expect_belief, expect_commitment, expect_sent
"""

from .agents import build_system, expect_belief, expect_commitment, expect_sent

__all__ = ["build_system", "expect_belief", "expect_commitment", "expect_sent"]
