"""The law registry, the architecture table and the output guard (control/registry.py, architectures.py,
control/safety.py): laws and architectures by name, a user's own among them, and one guard before a valve."""
from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from vehicle_dcc import architectures
from vehicle_dcc.architectures import Architecture, architecture, register_architecture
from vehicle_dcc.control import CornerController, MpidController
from vehicle_dcc.control.registry import (CornerLawBase, build_laws, corner_law_spec, make_corner_law,
                                          register_corner_law)
from vehicle_dcc.control.safety import SafeCornerLaw
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.model.scenarios import scenario_from_mapping
from vehicle_dcc.params import load_config
from vehicle_dcc.signals import FAULT_NONFINITE_INPUT, FAULT_REFERENCE_REJECTED, MODE_DCC, MODE_SERVO
from vehicle_dcc.sim.engine import run_inproc

CONFIG = load_config()
SHORT = scenario_from_mapping({"speed_m_s": 10.0, "duration_s": 0.2,
                               "road": {"components": [{"type": "bump", "start_m": 0.5, "length_m": 1.0,
                                                        "height_m": 0.02}]}},
                              default_name="short_bump", where="test")


class Overflowing(CornerLawBase):
    """A user's law that overflows to NaN from its third step on."""

    def __init__(self, corner, config):
        self.corner = corner

    def update_values(self, step, cap, rod, stroke, rate, reference=None):
        self.current_a = math.nan if step >= 2 else 0.001
        self.force_error_n = float(step)
        return self.current_a


class Damper(CornerLawBase):
    """A user's law: valve current against the stroke rate (a soft damper), for the engine tests."""

    def __init__(self, corner, config):
        self.rated = config.actuator.rated_current_a

    def update_values(self, step, cap, rod, stroke, rate, reference=None):
        self.current_a = max(-self.rated, min(self.rated, -0.02 * rate - 0.1 * stroke))
        self.disturbance_estimate, self.stroke_reference_m = rate, stroke   # what it was given, for the test
        return self.current_a


register_corner_law("test_overflowing", Overflowing)
register_corner_law("test_damper", Damper)
register_architecture(Architecture("test_damper", "damper", "test_damper", None, "active", "dcc"))


def test_the_builtin_architectures_name_their_laws_suspension_and_bus():
    assert architectures.builtin_names() == ("hps", "mpid", "dcc")
    hps, mpid, dcc = (architecture(n) for n in ("hps", "mpid", "dcc"))
    assert (hps.corner_law, hps.central_law, hps.suspension, hps.bus) == (None, None, "passive", None)
    assert (mpid.corner_law, mpid.central_law, mpid.suspension, mpid.bus) == ("servo", "mpid", "active", "centralized")
    assert (dcc.corner_law, dcc.central_law, dcc.suspension, dcc.bus) == ("dcc", None, "active", "dcc")
    assert architectures.for_bus("centralized") is mpid and architectures.controlled_names() == ("dcc", "mpid")
    assert corner_law_spec("servo").takes_reference and corner_law_spec("servo").mode_code == MODE_SERVO
    assert not corner_law_spec("dcc").takes_reference and corner_law_spec("dcc").mode_code == MODE_DCC
    assert corner_law_spec("dcc").live_gains and not corner_law_spec("servo").live_gains


def test_build_laws_gives_each_corner_its_guarded_law_and_the_central_one():
    central, corners = build_laws(CONFIG, "mpid")
    assert isinstance(central, MpidController)
    assert [c.corner for c in corners] == list(CONFIG.vehicle.geometry.ids)
    assert all(isinstance(c, SafeCornerLaw) and isinstance(c.law, CornerController) and c.law.mode == "servo"
               for c in corners)
    assert build_laws(CONFIG, "hps") == (None, None)
    central, corners = build_laws(CONFIG, "dcc")
    assert central is None and {c.law.mode for c in corners} == {"dcc"}


@pytest.mark.parametrize("bad, words", [
    ("nope", "controller = 'nope': one of hps, mpid, dcc"),
    ("", "controller = '': one of hps"),
])
def test_an_unknown_architecture_is_one_line_naming_it_and_the_known(bad, words):
    with pytest.raises(ConfigError, match=words):
        architecture(bad)


def test_an_unknown_law_and_a_taken_name_are_refused_by_name():
    with pytest.raises(ConfigError, match="corner law = 'nope': one of dcc, servo"):
        make_corner_law("nope", "l1", CONFIG)
    with pytest.raises(ConfigError, match="corner law 'dcc' is already registered"):
        register_corner_law("dcc", Damper)
    with pytest.raises(ConfigError, match="architecture 'dcc' is built in"):
        register_architecture(Architecture("dcc", "mine", "test_damper", None, "active", "dcc"), replace=True)


@pytest.mark.parametrize("fields, words", [
    (("x", "x", None, None, "active", "dcc"), "an active suspension needs a corner law"),
    (("x", "x", "dcc", None, "passive", None), "a passive one has none"),
    (("x", "x", "dcc", None, "semi", "dcc"), "suspension = 'semi'"),
    (("x", "x", "dcc", None, "active", "flexray"), "bus = 'flexray'"),
    (("9x", "x", "dcc", None, "active", "dcc"), "architecture name '9x'"),
])
def test_an_inconsistent_architecture_is_refused_with_its_reason(fields, words):
    with pytest.raises(ConfigError, match=words):
        Architecture(*fields)


def test_the_guard_turns_a_non_finite_current_into_null_with_fallback_and_the_fault():
    law = make_corner_law("test_overflowing", "l1", CONFIG)
    assert law.update_values(0, 1e7, 1e7, 0.0, 0.0) == 0.001 and not law.fallback
    assert law.update_values(2, 1e7, 1e7, 0.0, 0.0) == 0.0
    assert (law.current_a, law.saturated, law.fallback) == (0.0, False, True)
    assert law.faults & FAULT_NONFINITE_INPUT
    assert law.force_error_n == 2.0   # the telemetry stays the law's own
    command = law.command(2)
    assert command.current_a == 0.0 and command.fallback and command.faults & FAULT_NONFINITE_INPUT


def test_the_node_overrides_go_through_the_guard():
    law = make_corner_law("dcc", "l1", CONFIG)
    law.update_values(0, 1.25e7, 1.25e7, 0.0, 0.0)
    law.flag(FAULT_REFERENCE_REJECTED)
    assert law.faults & FAULT_REFERENCE_REJECTED and not law.fallback
    law.hold_null(16)
    assert (law.current_a, law.fallback, law.faults & 16) == (0.0, True, 16)


def test_a_users_law_runs_in_process_through_the_python_loop_and_is_recorded():
    """The engine steps a registered user law (the compiled loop takes only the built-in laws): the
    record holds the law's currents and telemetry, and the result is the same with the compiled loop off."""
    run = run_inproc(CONFIG, SHORT, "test_damper")
    again = run_inproc(CONFIG, SHORT, "test_damper", compiled_loop=False)
    current = run.record.signals["current_a"]
    assert run.steps == 50 and np.any(current != 0.0)
    for key, values in run.record.signals.items():
        assert np.array_equal(values, again.record.signals[key]), key
    # the law's telemetry holds what it was given: its current follows from it exactly
    rate, stroke = run.record.signals["disturbance_estimate"], run.record.signals["stroke_reference_m"]
    assert np.any(stroke != 0.0)   # (the realistic sensors give no stroke rate: rate stays 0)
    rated = CONFIG.actuator.rated_current_a
    assert np.array_equal(current, np.clip(-0.02 * rate - 0.1 * stroke, -rated, rated))


def test_a_law_file_named_in_the_environment_is_imported_when_its_name_is_asked_for(tmp_path):
    """What a node process does (it does not run the user's script): the name is unknown until the file
    the orchestrator hands it (VEHICLE_DCC_LAW_MODULES) is imported."""
    law_file = tmp_path / "my_law.py"
    law_file.write_text(textwrap.dedent("""
        from vehicle_dcc.architectures import Architecture, register_architecture
        from vehicle_dcc.control.registry import CornerLawBase, register_corner_law

        class Hold(CornerLawBase):
            def __init__(self, corner, config):
                pass
            def update_values(self, step, cap, rod, stroke, rate, reference=None):
                return 0.0

        register_corner_law("env_hold", Hold)
        register_architecture(Architecture("env_hold", "hold", "env_hold", None, "active", "dcc"))
    """))
    code = textwrap.dedent("""
        import os, sys
        from vehicle_dcc import architectures
        from vehicle_dcc.control.registry import make_corner_law
        from vehicle_dcc.params import load_config
        arch = architectures.architecture("env_hold")
        law = make_corner_law(arch.corner_law, "l1", load_config())
        print(arch.suspension, type(law.law).__name__, law.update_values(0, 1.0, 1.0, 0.0, 0.0))
    """)
    env = {**__import__("os").environ, architectures.USER_MODULES_ENV: str(law_file)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["active", "Hold", "0.0"]
    env[architectures.USER_MODULES_ENV] = str(tmp_path / "missing.py")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode != 0 and "missing.py: no such file" in out.stderr


def test_a_law_registered_from_a_users_file_is_handed_to_the_node_processes_of_its_runs_only():
    """This test file registered test_damper: the node environment of a test_damper run names this file; a
    built-in architecture's nodes get none of it (they declare and run the package's laws alone)."""
    from vehicle_dcc.ros.orchestrate import node_environment  # noqa: PLC0415

    env = node_environment(7, "test_damper")
    assert __file__ in env[architectures.USER_MODULES_ENV].split(":") and env["ROS_DOMAIN_ID"] == "7"
    for builtin in ("hps", "mpid", "dcc"):
        assert architectures.USER_MODULES_ENV not in node_environment(7, builtin)


def test_simulate_runs_a_law_file_given_on_the_command_line():
    """`vehicle-dcc simulate --law-module FILE --controller NAME`: the file's architecture by name; an unknown
    name or a missing file is one error line."""
    example = str(Path(__file__).resolve().parents[2] / "examples" / "custom_law.py")
    base = [sys.executable, "-m", "vehicle_dcc.cli", "simulate", "--scenario", "convex10", "--duration", "0.2"]
    out = subprocess.run([*base, "--law-module", example, "--controller", "stroke_hold"], capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["controller"] == "stroke_hold" and doc["steps"] == 50
    for extra, words in ((["--controller", "stroke_hold"], "controller = 'stroke_hold': one of hps, mpid, dcc"),
                         (["--law-module", "nope.py", "--controller", "dcc"], "--law-module nope.py: no such file")):
        out = subprocess.run([*base, *extra], capture_output=True, text=True, timeout=300)
        assert out.returncode == 2 and words in out.stderr and "Traceback" not in out.stderr, out.stderr
