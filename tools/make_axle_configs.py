"""Write config/vehicle_dcc_{2,4,5,6}axle.yaml from the 3-axle file (run from the repository root).

Per-corner values (masses, tires, actuator, passive suspension) are the paper's 3-axle ones. What
changes with the axle count, and why (docs/physics.md, "Multi-axle vehicles"):
* axle positions: symmetric about the CG, so the equal 55 kN corner loads really balance the body
  (sum x_i = 0), unlike the paper's 3-axle layout;
* body mass 2N * 5500 kg (every corner carries m_s);
* roll inertia scaled with the mass (same track and body section);
* pitch inertia scaled with the mass and with the mean squared axle distance from the CG, i.e. the
  3-axle truck's ratio of pitch radius of gyration to axle spread is kept.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

LAYOUTS = {
    2: (1.8875, -1.8875),                       # paper's front axle to tandem centre (3.775 m), CG midway
    4: (3.125, 1.475, -1.475, -3.125),          # two tandems lc = 1.65 m apart, 2.95 m (la + lb) between
    5: (3.3, 1.65, 0.0, -1.65, -3.3),           # uniform lc spacing (crane-style chassis)
    6: (4.125, 2.475, 0.825, -0.825, -2.475, -4.125),
}
BASE_AXLES = (1.8875, -1.0625, -2.7125)
BASE_MASS, BASE_IX, BASE_IY, CORNER_MASS = 33000.0, 26506.0, 78593.0, 5500.0


def mean_square(xs):
    return sum(x * x for x in xs) / len(xs)


def main() -> None:
    base = subprocess.run(["git", "show", "HEAD:config/vehicle_dcc.yaml"], check=True, capture_output=True,
                          text=True).stdout
    for axles, xs in LAYOUTS.items():
        mass = 2 * axles * CORNER_MASS
        ix = BASE_IX * mass / BASE_MASS
        iy = BASE_IY * (mass / BASE_MASS) * mean_square(xs) / mean_square(BASE_AXLES)
        text = base
        header = (f"# Built-in parameters of a {axles}-axle variant of the paper's truck (written by "
                  "tools/make_axle_configs.py;\n# per-corner values as the 3-axle file, layout and body "
                  "inertias as documented there and in docs/physics.md).\n")
        text = re.sub(r"\A(#.*\n)+", header, text)
        text = re.sub(r"axle_positions_m: \[.*?\]\s*#.*", f"axle_positions_m: [{', '.join(str(x) for x in xs)}]"
                      "   # symmetric about the CG: sum x_i = 0", text)
        text = re.sub(r"body_mass_kg: [0-9.e+]+\s*#.*", f"body_mass_kg: {mass:.1f}                           "
                      f"# 2N * 5500", text)
        text = re.sub(r"pitch_inertia_kg_m2: [0-9.e+]+\s*#.*", f"pitch_inertia_kg_m2: {iy:.1f}                    "
                      "# Iy scaled with mass and mean x_i^2", text)
        text = re.sub(r"roll_inertia_kg_m2: [0-9.e+]+\s*#.*", f"roll_inertia_kg_m2: {ix:.1f}                     "
                      "# Ix scaled with mass", text)
        Path(f"config/vehicle_dcc_{axles}axle.yaml").write_text(text)
        print(f"{axles} axles: M = {mass:.0f} kg, Ix = {ix:.0f}, Iy = {iy:.0f} kg m^2")


if __name__ == "__main__":
    main()
