"""Static equilibrium of the plant: every corner carries its load, the chambers hold 55 kN."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from physics_helpers import run, scenario

from vehicle_dcc.model.plant import ST_BODY_COUNT, Plant, static_pressures
from vehicle_dcc.params import load_config


def test_static_pressures_match_the_closed_form_for_55_kn():
    act = load_config().actuator
    assert act.return_pressure_pa == 0.0
    p1, p2 = static_pressures(act, 55_000.0)
    # docs/paper.md §2: P1 = (F + Ps A2)/(A1 + A2), P2 = Ps - P1 when Pr = 0 (hand numbers 12.464 / 12.536 MPa).
    assert p1 == pytest.approx((55_000.0 + 2.5e7 * 1.25e-3) / (5.67e-3 + 1.25e-3), rel=1e-12)
    assert p1 == pytest.approx(12.464e6, abs=1e3)
    assert p2 == pytest.approx(12.536e6, abs=1e3)
    assert p1 * 5.67e-3 - p2 * 1.25e-3 == pytest.approx(55_000.0, rel=1e-12)


def test_static_pressures_follow_a_nonzero_return_pressure():
    act = load_config().replace(actuator={"return_pressure_pa": 5.0e5}).actuator
    p1, p2 = static_pressures(act, 55_000.0)
    assert p1 + p2 == pytest.approx(2.5e7 + 5.0e5, rel=1e-12)
    assert p1 * act.cap_area_m2 - p2 * act.rod_area_m2 == pytest.approx(55_000.0, rel=1e-12)


@pytest.mark.parametrize("axles", [2, 3, 4, 5, 6])
@pytest.mark.parametrize("suspension", ["active", "passive"])
def test_vehicle_at_rest_stays_at_rest_with_every_corner_loaded(axles, suspension):
    config = load_config(axles=axles)
    plant = Plant(config, scenario(duration_s=1.0), suspension=suspension)
    rates = plant.rates()
    # Body and wheels: no acceleration at all at the deviation-form equilibrium.
    assert np.max(np.abs(rates[:ST_BODY_COUNT + 2 * plant.corners])) < 1e-9
    log = run(plant)
    corners = 2 * axles
    static = config.vehicle.corner_static_force_n
    tire_static = (config.vehicle.corner_static_mass_kg + config.vehicle.unsprung_mass_kg) * config.vehicle.gravity_m_s2
    assert_allclose(log["actuator_force_n"], np.full((len(log["time_s"]), corners), static), rtol=1e-6)
    assert_allclose(log["tire_force_n"], np.full((len(log["time_s"]), corners), tire_static), rtol=1e-6)
    # Active corners creep by the internal leakage Ct (P1 - P2) ~ 3e-10 m^3/s: micrometres per second.
    creep = 1e-6 if suspension == "active" else 1e-12
    assert np.max(np.abs(log["heave_m"])) < creep
    assert np.max(np.abs(log["stroke_m"])) < creep


def test_pressure_rates_at_rest_are_only_the_internal_leakage():
    config = load_config()
    plant = Plant(config, scenario(), suspension="active")
    act = config.actuator
    p1, p2 = static_pressures(act, config.vehicle.corner_static_force_n)
    leak = act.leakage_m3_s_pa * (p1 - p2)
    rates = plant.rates()
    assert_allclose(rates[plant.layout.cap_pressure], -act.bulk_modulus_pa / act.cap_volume_m3 * leak, rtol=1e-9)
    assert_allclose(rates[plant.layout.rod_pressure], act.bulk_modulus_pa / act.rod_volume_m3 * leak, rtol=1e-9)
    # The residual (pressure rates scaled by Ps) is the rod chamber's leakage rate, nothing else.
    expected = act.bulk_modulus_pa / act.rod_volume_m3 * abs(leak) / act.supply_pressure_pa
    assert plant.equilibrium_residual() == pytest.approx(expected, rel=1e-9)


def test_axle_layouts_of_the_multi_axle_files_balance_equal_corner_loads():
    for axles in (2, 4, 5, 6):
        vehicle = load_config(axles=axles).vehicle
        assert sum(vehicle.axle_positions_m) == pytest.approx(0.0, abs=1e-12)
        assert vehicle.body_mass_kg == pytest.approx(2 * axles * vehicle.corner_static_mass_kg)
    # The paper's own 3-axle layout does not (docs/paper.md §1): equal loads leave a pitch moment.
    three = load_config().vehicle
    assert sum(2 * x * three.corner_static_force_n for x in three.axle_positions_m) == pytest.approx(-207_625.0)
