"""docs/parameters.md is the schema, rendered: every parameter with its default, unit, range and description,
what each node declares, and the checks between sections. The test fails when the file and the code differ;
``.venv/bin/python test/kernel/test_parameters_doc.py`` writes it again."""
from __future__ import annotations

import sys
from pathlib import Path

DOC = Path(__file__).resolve().parents[2] / "docs" / "parameters.md"
MAX_LINES = 300

INTRO = """\
# Parameters

Generated from `vehicle_dcc/params.py` by `test/kernel/test_parameters_doc.py` (run it as a script to write this
file again; the test fails when the two differ). Every value is SI; a name carries its unit.

**Where a value lives.** The defaults have one home, the code: each project parameter is a field of a section
dataclass in `vehicle_dcc/params.py`, each node-local one an entry of `NODE_LOCAL_PARAMETERS` there.
`config/vehicle_dcc.yaml`, the file users copy, lists every project parameter with exactly its code default; the
2-, 4-, 5- and 6-axle files name only what differs from it (tests in `test/kernel/test_params.py` and
`test/kernel/test_param_defaults.py`). Overlays (`config/ideal_actuator.yaml`, `config/paper_simulation.yaml` ...)
name what they change. `load_config()` reads the base file of the axle count, then each overlay.

**Who declares what.** A ROS node declares the project parameters its laws read, traced rather than listed
(`NODE_PARAMETERS` in `vehicle_dcc/sim/batch.py`: a few steps of every registered law, and of the plant, over a
configuration that records each field read, every choice that changes what is read tried in turn, plus what the
node reads itself), and its own parameters below, through `ros/nodes/common.py`
(`declare_project_parameters`, `declare_node_parameters`). A bad value is one error line naming it.
"""


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _default(spec) -> str:
    value = spec.default
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f"`{value}`" if value else "''"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _range(spec) -> str:
    return spec.range_text().replace(", ", " and ", 1) if not spec.choices else ", ".join(spec.choices)


def _table(specs, short, first: tuple[str, callable] | None = None) -> list[str]:
    """A markdown table of ``specs``; ``first``: (heading, spec -> text) of an extra first column."""
    head = f"| {first[0]} " if first else ""
    rows = [f"{head}| name | default | unit | range | description |", "|---" * (6 if first else 5) + "|"]
    for spec in specs:
        lead = f"| {first[1](spec)} " if first else ""
        rows.append(f"{lead}| `{short(spec.name)}` | {_cell(_default(spec))} | {_cell(spec.unit)} | "
                    f"{_cell(_range(spec))} | {_cell(spec.description)} |")
    return rows


def _node_summary() -> list[str]:
    from vehicle_dcc.params import ALL_SECTIONS, parameter_specs
    from vehicle_dcc.sim.batch import NODE_PARAMETERS

    lines = []
    for role, names in NODE_PARAMETERS.items():
        parts = []
        for section in ALL_SECTIONS:
            inside = [n.split(".", 1)[1] for n in names if n.startswith(section + ".")]
            every = [n for n in parameter_specs() if n.startswith(section + ".")]
            if len(inside) == len(every):
                parts.append(f"`{section}` (all)")
            elif inside:
                parts.append(f"`{section}`: " + ", ".join(inside))
        lines.append(f"- `{role}`: " + "; ".join(parts))
    return lines


def render() -> str:
    from vehicle_dcc.params import (ALL_SECTIONS, FORCE_TARGET_BAND, NODE_LOCAL_GROUPS, NODE_LOCAL_PARAMETERS,
                                    ProjectConfig, parameter_specs)

    specs = parameter_specs()
    out = [INTRO, "## Project parameters", ""]
    for section, cls in ALL_SECTIONS.items():
        summary = " ".join((cls.__doc__ or "").split("\n\n")[0].split())
        out += [f"### `{section}`: {summary}", ""]
        out += _table([s for n, s in specs.items() if n.startswith(section + ".")], lambda n: n.split(".", 1)[1])
        out.append("")
    out += ["## Checks between sections", ""]
    low, high = FORCE_TARGET_BAND
    doc = (ProjectConfig.__post_init__.__doc__ or "").replace(":data:`FORCE_TARGET_BAND`", f"[{low:g}, {high:g}]")
    bullets = doc.split("\n\n", 1)[1] if "\n\n" in doc else ""
    out += [" ".join(b.split()) and "* " + " ".join(b.split()) for b in bullets.split("* ") if b.strip()]
    out += ["", "## What each node declares of them (derived)", ""] + _node_summary()
    out += ["", "## Node-local parameters", "", "Each node's own, read once at start (read-only).", ""]
    roles = [(role, spec) for role in NODE_LOCAL_GROUPS for spec in NODE_LOCAL_PARAMETERS[role]]
    by_spec = {id(spec): role for role, spec in roles}
    out += _table([spec for _, spec in roles], lambda n: n, ("node", lambda spec: f"`{by_spec[id(spec)]}`"))
    groups = [(key, spec) for key in NODE_LOCAL_PARAMETERS if key not in NODE_LOCAL_GROUPS
              for spec in NODE_LOCAL_PARAMETERS[key]]
    users = {key: ", ".join(r for r, g in NODE_LOCAL_GROUPS.items() if key in g) for key, _ in groups}
    by_group = {id(spec): key for key, spec in groups}
    out += ["", "Groups several nodes declare (the node column says which):", ""]
    out += _table([spec for _, spec in groups], lambda n: n,
                  ("group (nodes)", lambda spec: f"`{by_group[id(spec)]}` ({users[by_group[id(spec)]]})"))
    return "\n".join(out).rstrip() + "\n"


def test_docs_parameters_md_is_the_schema_rendered():
    """Mutation: change a default, a range or a description in params.py (or a law's reads) without writing the
    doc again -> the file differs."""
    text = render()
    assert len(text.splitlines()) <= MAX_LINES
    assert DOC.read_text() == text, f"docs/parameters.md is out of date: run {Path(__file__).name} as a script"


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    DOC.write_text(render())
    print(f"wrote {DOC} ({len(render().splitlines())} lines)")
