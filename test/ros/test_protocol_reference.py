"""The servo corner's reference policy (ros/protocol/reference_policy.py) as a plain object: steps, references
and times are numbers handed to it, no DDS, no clock, no sleep."""
import pytest

from vehicle_dcc.bus.secoc import ACCEPTED, STALE, ReferenceVerifier, ReferenceSigner
from vehicle_dcc.control import initial_reference
from vehicle_dcc.ros.protocol.reference_policy import DUPLICATE, WAIT, ReferencePolicy
from vehicle_dcc.signals import StrokeReferenceSample

PERIOD_NS = 4_000_000  # 4 ms
KEY = bytes(range(32))


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class Link:
    """A bus model that tags what it hands on, so a test sees that the reference went through it."""

    def __init__(self) -> None:
        self.used = []

    def use(self, step, sample):
        self.used.append((step, sample.step if sample is not None else None))
        return sample


def policy(late_reference="wait", *, run_steps=0, present=True, verifier=None, timeout_s=2.0, latency=1):
    clock, link, central = Clock(), Link(), {"present": present}
    p = ReferencePolicy(latency_steps=latency, period_ns=PERIOD_NS, reference_timeout_s=timeout_s,
                        late_reference=late_reference, run_steps=run_steps, central_present=lambda: central["present"],
                        link=link, verifier=verifier, clock=clock)
    return p, clock, link, central


def give(p, step, freshness=None, newest=None):
    """The reference tagged ``step`` (stroke 1 mm x step) reaching the policy; its verdict."""
    return p.receive(step, 0.001 * step, 0.0, 0.0, step + 1 if freshness is None else freshness, b"",
                     step if newest is None else newest)


def answer(p, step, give_up=False):
    """What ``step`` applies; answered (as the node does) unless it waits."""
    got = p.reference_for(step, give_up)
    if got is not WAIT:
        p.answered(step)
    return got


def test_lockstep_step_k_applies_reference_k_minus_1_and_step_0_waits_for_the_handshake():
    p, clock, link, _ = policy()
    assert answer(p, 0) is WAIT and 0 in p.waiting_since
    assert give(p, 0) == ACCEPTED and p.is_handshake(0)
    assert answer(p, 0) == initial_reference(0)  # the handshake came, the stroke at rest is applied
    assert p.waiting_since == {} and p.due_later(0)
    applied = answer(p, 1)
    assert applied.step == 0 and link.used == [(0, 0)]  # reference 0 at step 1, through the bus model
    assert answer(p, 2) is WAIT  # reference 1 is not here
    give(p, 1)
    assert answer(p, 2).step == 1
    assert set(p.references) == set()  # done with once the step applying it is answered


def test_with_latency_0_a_step_applies_its_own_reference_and_has_no_handshake():
    p, *_ = policy(latency=0)
    assert not p.is_handshake(0)
    assert answer(p, 0) is WAIT
    give(p, 0)
    assert answer(p, 0).step == 0


def test_the_last_step_waits_for_its_own_reference_in_lockstep_only():
    for late, waits in (("wait", True), ("hold", False)):
        p, *_ = policy(late, run_steps=3)
        give(p, 0)
        answer(p, 0)
        give(p, 1)
        answer(p, 1)
        give(p, 1 + 0)  # a duplicate does nothing
        assert (answer(p, 2) is WAIT) == waits, late
        if waits:
            assert p.is_handshake(2) and give(p, 2) == ACCEPTED
            assert answer(p, 2).step == 1  # the closing handshake's reference is never applied


def test_hold_applies_the_newest_reference_and_counts_it_late():
    p, *_ = policy("hold")
    give(p, 0)
    answer(p, 0)
    assert answer(p, 1).step == 0 and p.late_references == 0
    assert answer(p, 2).step == 0  # reference 1 is late: 0 is held
    assert (p.late_references, p.late_reference_steps) == (1, [2])
    give(p, 1)
    assert not p.due_later(1) and p.references_after_answer == 1  # too late for step 2, kept
    assert answer(p, 3).step == 1  # reference 2 late too: the newest, 1, is held
    assert p.late_reference_steps == [2, 3]


def test_a_held_reference_older_than_the_timeout_is_none():
    p, *_ = policy("hold", timeout_s=0.02)  # 5 steps of 4 ms
    give(p, 0)
    answer(p, 0)
    answer(p, 1)
    assert answer(p, 6).step == 0  # source 5: 5 steps = 20 ms old, not older than the timeout
    assert answer(p, 7) is None  # source 6: 24 ms old
    assert p.applied_reference is None


def test_lockstep_waits_only_while_a_central_node_is_there():
    p, clock, _, central = policy()
    give(p, 0)
    answer(p, 0)
    central["present"] = False
    assert answer(p, 2) is None and p.waiting_since == {}  # reference 1 never comes: no reference, no wait


def test_the_timeout_gives_up_once_and_the_central_node_counts_as_silent_until_a_reference_comes():
    p, clock, link, _ = policy(timeout_s=2.0)
    give(p, 0)
    answer(p, 0)
    answer(p, 1)
    clock.now = 10.0
    assert answer(p, 2) is WAIT and p.waiting_since == {2: 10.0}  # for reference 1
    assert p.timed_out(11.999) == []
    assert p.timed_out(12.0) == [2]
    assert p.go_silent() and not p.go_silent()  # True only the first time
    assert answer(p, 2, give_up=True) is None and link.used[-1] == (1, None)
    assert p.waiting_since == {}
    assert answer(p, 3) is None and p.waiting_since == {}  # silent: no wait, no reference
    give(p, 3)
    assert p.came_back and not p.central_silent
    assert answer(p, 4).step == 3
    assert answer(p, 5) is WAIT  # waits again (reference 4)


def test_a_wait_keeps_its_first_start_and_answering_ends_it():
    p, clock, *_ = policy()
    give(p, 0)
    answer(p, 0)
    answer(p, 1)
    clock.now = 1.0
    assert p.reference_for(2) is WAIT
    clock.now = 1.5
    assert p.reference_for(2) is WAIT and p.waiting_since == {2: 1.0}
    assert p.reference_for(3) is WAIT and p.waiting_since == {2: 1.0, 3: 1.5}
    p.references[2] = StrokeReferenceSample(2, 0.0, 0.0, 0.0)
    assert answer(p, 3).step == 2 and p.waiting_since == {}  # step 3 answered: the older wait is over too


def test_secoc_judges_every_reference_and_a_stale_authentic_one_ends_the_silence():
    signer = ReferenceSigner(KEY, "l1")
    p, *_ = policy(verifier=ReferenceVerifier(KEY, "l1", latency_steps=1))

    def signed(step, freshness, newest):
        mac = signer.mac(step, 0.001 * step, 0.0, 0.0, freshness)
        return p.receive(step, 0.001 * step, 0.0, 0.0, freshness, mac, newest)

    assert signed(0, 1, 0) == ACCEPTED
    assert signed(0, 1, 0) == DUPLICATE and not p.rejected
    assert p.receive(1, 0.001, 0.0, 0.0, 2, b"", 1) == "forged" and p.rejected and 1 not in p.references
    p.rejected = False
    answer(p, 0)
    p.go_silent()
    assert signed(0, 3, 10) == STALE and not p.central_silent and p.rejected  # back, catching up
    assert p.newest_reference_step == 0


def test_an_unknown_late_reference_mode_is_refused_by_name():
    with pytest.raises(ValueError, match="late_reference = 'later'"):
        policy("later")


def test_the_totals_report_what_was_counted_under_the_same_names_as_without_a_policy():
    p, *_ = policy("hold")
    give(p, 0)
    answer(p, 0)
    answer(p, 1)
    answer(p, 2)
    assert p.totals() == {"late_reference": "hold", "late_references": 1, "late_reference_steps": [2],
                          "references_after_answer": 0, "newest_reference_step": 0}
    assert set(p.totals()) == set(ReferencePolicy.NO_TOTALS)
