"""BusImpairment: delay, jitter, loss and freshness ordering against counts worked out by hand."""
from __future__ import annotations

import pytest

from vehicle_dcc.bus.impairment import BusImpairment
from vehicle_dcc.errors import ConfigError


def _run(imp: BusImpairment, cycles: int) -> dict[int, list[int]]:
    arrivals = {}
    for k in range(cycles):
        imp.send(k, k)
        arrivals[k] = imp.receive(k)
    return arrivals


def test_ideal_bus_delivers_every_sample_in_its_own_cycle():
    imp = BusImpairment()
    assert imp.is_ideal
    assert _run(imp, 20) == {k: [k] for k in range(20)}


def test_fixed_delay_shifts_by_whole_cycles():
    arrivals = _run(BusImpairment(delay_cycles=3), 10)
    assert all(arrivals[k] == [] for k in range(3))
    assert all(arrivals[k] == [k - 3] for k in range(3, 10))


def test_jitter_never_delivers_early_or_late_and_never_out_of_order():
    imp = BusImpairment(delay_cycles=1, jitter_cycles=2, seed=4)
    arrivals = _run(imp, 400)
    seen = [s for k in range(400) for s in arrivals[k]]
    assert seen == sorted(seen)  # newest-wins: never an older sample after a newer one
    for k, samples in arrivals.items():
        assert all(1 <= k - s <= 3 for s in samples)
    stats = imp.stats()
    assert stats["delivered"] + stats["superseded"] + stats["in_flight"] == stats["sent"] == 400
    assert stats["superseded"] > 0  # with 3 possible delays some samples are overtaken


def test_loss_rate_matches_probability_within_binomial_bounds():
    imp = BusImpairment(loss_prob=0.2, seed=11)
    _run(imp, 5000)
    # binomial(5000, 0.2): mean 1000, sd 28.3; 5 sd bounds
    assert 1000 - 5 * 28.3 < imp.lost < 1000 + 5 * 28.3
    assert imp.delivered == 5000 - imp.lost


def test_same_seed_same_losses_and_streams_are_independent():
    a = _run(BusImpairment(loss_prob=0.3, jitter_cycles=1, seed=5), 300)
    b = _run(BusImpairment(loss_prob=0.3, jitter_cycles=1, seed=5), 300)
    assert a == b
    base = BusImpairment(loss_prob=0.3, seed=5)
    s1 = _run(base.for_stream("/corner/l1/stroke_reference"), 300)
    s2 = _run(base.for_stream("/corner/r1/stroke_reference"), 300)
    assert s1 != s2
    assert _run(base.for_stream("/corner/l1/stroke_reference"), 300) == s1


def test_latest_holds_none_when_nothing_arrived():
    imp = BusImpairment(delay_cycles=2)
    imp.send(0, "a")
    assert imp.latest(0) is None and imp.latest(1) is None
    assert imp.latest(2) == "a"


@pytest.mark.parametrize("kwargs, field", [({"delay_cycles": -1}, "delay_cycles"), ({"jitter_cycles": 1.5}, "jitter"),
                                           ({"loss_prob": 1.0}, "loss_prob"), ({"loss_prob": float("nan")}, "loss"),
                                           ({"seed": -3}, "seed")])
def test_bad_settings_are_config_errors_naming_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        BusImpairment(**kwargs)
