"""Paths a shell can pass but no file can have: each is one error line naming it, never a traceback.

Found by the CLI property in test_bad_input_properties.py run with fresh random cases: a NUL byte in
a path makes Python raise ValueError before the OS is asked, and ``--worker`` with a spec file that
does not exist raised FileNotFoundError.
"""
from __future__ import annotations

import pytest

from vehicle_dcc.cli import main
from vehicle_dcc.commands._runner import write_json
from vehicle_dcc.errors import ConfigError


@pytest.mark.parametrize("argv, prefix, named", [
    (["design-impedance", "--params", "bad\x00name.yaml"], "vehicle-dcc: error:", "bad\\x00name.yaml"),
    (["modes", "--json", "out\x00.json"], "vehicle-dcc: error:", "out\\x00.json"),
    (["road", "--scenario", "convex10", "--csv", "r\x00.csv"], "vehicle-dcc: error:", "r\\x00.csv"),
    (["bus-traffic", "--worker", "nan"], "vehicle-dcc bus-traffic: error:", "--worker 'nan'"),
])
def test_a_path_no_file_can_have_is_one_error_line_naming_it(argv, prefix, named, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), err
    assert named in lines[0], err


def test_a_parameter_file_path_with_a_nul_byte_is_a_config_error():
    """The loader is public API too (load_config), so it names such a path itself."""
    from vehicle_dcc import load_config  # noqa: PLC0415

    with pytest.raises(ConfigError, match=r"cannot read parameter file 'a\\x00.yaml'"):
        load_config("a\x00.yaml")


def test_every_json_output_names_a_nul_path():
    with pytest.raises(ConfigError, match=r"--json 'out\\x00.json': cannot write"):
        write_json("out\x00.json", {"a": 1})
