"""Write config/vehicle_dcc_{2,4,5,6}axle.yaml: what differs from the 3-axle defaults (run from the repository root).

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


HEADER = """\
# Built-in parameters of a {axles}-axle variant of the paper's truck: only what differs from the 3-axle defaults
# (vehicle_dcc/params.py, listed in config/vehicle_dcc.yaml); every other parameter, per-corner values included,
# is the 3-axle file's. The layout and the body's mass and inertias follow tools/make_axle_configs.py and
# docs/physics.md ("Multi-axle vehicles"); test/kernel/test_param_defaults.py checks that this file restates no default.
"""
# The corner gains these files shipped with before the 3-axle corner was redesigned; kept as they were.
KEPT_FORCE_LOOP = """\
    force_loop:
      # The corner gains these files shipped with before the 3-axle corner's redesign (w_f 112 rad/s, r_I
      # 0.101806 1/s; docs/corner-design.md), which did not regenerate them. Kept, so that multi-axle runs stay
      # what they were; whether they should follow the 3-axle design is an open question, not a decision.
      crossover_rad_s: 128.0
      integral_rate_1_s: 0.2
"""


def axle_file(axles: int, xs) -> str:
    """The whole file of the ``axles``-axle variant: its layout and body, and the kept corner gains."""
    mass = 2 * axles * CORNER_MASS
    ix = BASE_IX * mass / BASE_MASS
    iy = BASE_IY * (mass / BASE_MASS) * mean_square(xs) / mean_square(BASE_AXLES)
    return (HEADER.format(axles=axles) + "/**:\n  ros__parameters:\n    vehicle:\n"
            f"      axle_positions_m: [{', '.join(str(x) for x in xs)}]   # symmetric about the CG: sum x_i = 0\n"
            f"      body_mass_kg: {mass:.1f}                           # 2N * 5500\n"
            f"      pitch_inertia_kg_m2: {iy:.1f}                    # Iy scaled with mass and mean x_i^2\n"
            f"      roll_inertia_kg_m2: {ix:.1f}                     # Ix scaled with mass\n"
            + KEPT_FORCE_LOOP)


def main() -> None:
    for axles, xs in LAYOUTS.items():
        Path(f"config/vehicle_dcc_{axles}axle.yaml").write_text(axle_file(axles, xs))
        print(f"{axles} axles: written config/vehicle_dcc_{axles}axle.yaml")


if __name__ == "__main__":
    main()
