"""Test-session isolation: one ROS_DOMAIN_ID per pytest session, discovery on localhost only.

Set at import time, before any test imports rclpy, and inherited by every node process a test
starts, so concurrent test sessions (and anything else on the machine) never see each other.
"""
import os

import pytest
from hypothesis import settings

from vehicle_dcc.ros.env import CLAIMED_ENV, DomainClaim, isolated_environment

# Property tests draw the same cases on every run ("ci", the default), so a red CI run can be re-run
# and a green one is not luck; HYPOTHESIS_PROFILE=explore searches new cases (random seed, example
# database) for finding bugs on purpose. A case explore finds belongs in the code fix and, if the
# fixed seed does not reach it, in an @example.
settings.register_profile("ci", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

# Claimed for the whole session (a free id, locked), so no concurrent run or session on this machine
# shares it; the runs the tests start use it through VEHICLE_DCC_DOMAIN_CLAIMED.
_SESSION_CLAIM = DomainClaim().__enter__()
SESSION_DOMAIN_ID = _SESSION_CLAIM.domain_id
os.environ.update(isolated_environment(SESSION_DOMAIN_ID))
os.environ[CLAIMED_ENV] = str(SESSION_DOMAIN_ID)


def pytest_configure(config):
    config.addinivalue_line("markers", "control_quality: the deterministic control-quality simulations (slow "
                            "group; `pytest -m control_quality` runs them alone, `-m 'not control_quality'` skips them)")


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return SESSION_DOMAIN_ID


@pytest.fixture()
def rclpy_context():
    """An initialised rclpy context for one test, shut down afterwards even if the test fails."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
