"""Test-session isolation: one ROS_DOMAIN_ID per pytest session, discovery on localhost only.

Set at import time, before any test imports rclpy, and inherited by every node process a test
starts, so concurrent test sessions (and anything else on the machine) never see each other.
"""
import os

import pytest

from vehicle_dcc.ros_env import CLAIMED_ENV, DomainClaim, isolated_environment

# Claimed for the whole session (a free id, locked), so no concurrent run or session on this machine
# shares it; the runs the tests start use it through VEHICLE_DCC_DOMAIN_CLAIMED.
_SESSION_CLAIM = DomainClaim().__enter__()
SESSION_DOMAIN_ID = _SESSION_CLAIM.domain_id
os.environ.update(isolated_environment(SESSION_DOMAIN_ID))
os.environ[CLAIMED_ENV] = str(SESSION_DOMAIN_ID)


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
