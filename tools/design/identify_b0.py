"""Step test that identifies the NFITSMC's nominal input gain b0 (not given by the paper).

Full truck standing on a flat road, every valve at null, then a 1 mA current step on corner l1.
Prints the stroke-rate response and three readings of b0 [(m/s^2)/A]: mean acceleration over the
first control period, the peak acceleration, and K_v / tau63 (steady rate gain over the 63 % rise
time). See docs/interpretation.md "Controllers" for how the tuned set uses it.
"""
from __future__ import annotations

import argparse

import numpy as np

from vehicle_dcc.params import load_config
from vehicle_dcc.model.plant import Plant
from vehicle_dcc.model.scenarios import scenario_from_mapping


def main() -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args()
    config = load_config()
    flat = scenario_from_mapping({"speed_m_s": 0.0, "duration_s": 1.0, "road": {"components": []}},
                                 default_name="flat", where="identify_b0")
    plant = Plant(config, flat, suspension="active")
    step_a = 0.001
    currents = np.zeros(config.vehicle.geometry.count)
    currents[0] = step_a
    period = config.simulation.control_period_s
    rate = []
    for _ in range(100):
        rate.append(plant.corner_measurements()[0].stroke_rate_m_s)
        plant.advance(currents)
    rate = np.array(rate)
    accel = np.diff(rate) / period
    steady = float(rate[-25:].mean())
    rise = int(np.argmax(rate > 0.632 * steady)) * period
    print("stroke rate after a 1 mA step [m/s], per 4 ms:", np.round(rate[:16], 4).tolist())
    print(f"steady rate gain K_v = {steady / step_a:.1f} (m/s)/A, 63 % rise time {rise * 1e3:.0f} ms")
    print(f"b0 readings [(m/s^2)/A]: first period {accel[0] / step_a:.0f}, peak {accel.max() / step_a:.0f}, "
          f"K_v/tau63 {steady / step_a / rise:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
