"""A study specification (YAML): what to run, validated in full before anything runs, and expanded lazily.

This module owns the spec format (docs/study-spec.md has it with an example per use)::

    name: iso_grid                  # optional; the file's stem by default
    description: "..."
    axles: 3                        # optional: the built-in parameter file for this axle count
    controllers: [hps, dcc]         # hps | mpid | dcc | ideal (the ideal impedance the DCC emulates)
    overlays: [ideal_actuator]      # parameter files over the built-in one, for every run; or a mapping
                                    # variant name -> list of files: an axis of plant variants
    calibrate_force_target: false   # true: every run's dcc.force_target_n = its corner_static_mass_kg * g
    scenarios:                      # at least one entry; each one of (vehicle_dcc.study.scenarios):
      - file: convex10              # a built-in scenario or a scenario file; optional duration_s
      - iso: {classes: [A, C], speeds_km_h: [20, 40], seeds: [5000, 5001], duration_s: 10}
      - obstacle: {types: [bump], heights_m: [0.05, 0.1], lengths_m: [1.0], speeds_km_h: [10, 20]}
    parameters:
      grid:                         # the cross product of every axis
        dcc.stiffness: [1000, 3000]                         # values
        force_loop.stiffness_n_m: {logspace: [5.0e4, 1.0e6, 5]}   # or {linspace: [low, high, count]}
        sprung_mass: {scale: [vehicle.body_mass_kg, vehicle.corner_static_mass_kg], values: [0.8, 1.2]}
      random:                       # seeded draws (Monte Carlo); every grid point gets the same draws
        draws: 100
        seed: 1
        axes:
          tolerances.bulk_modulus_factor: {distribution: uniform, low: 0.7, high: 1.3}
          vehicle.tire_stiffness_n_m: {distribution: normal, mean: 1.9e6, std: 1.0e5, low: 1.6e6, high: 2.2e6}
          actuator.friction_coulomb_n: {distribution: log-uniform, low: 250, high: 1000}

An axis is a dotted parameter of the loader's schema (``params.parameter_specs``), or a named factor
(``scale: [paths]``) that multiplies each listed parameter's value. Every axis value, and both bounds of
every distribution, is applied to the base configuration through the loader before the study starts, so
an unknown path, a value out of the loader's range, a bad distribution or an empty axis is one error
line naming it. A combination of values that the loader's cross-checks refuse is left to its run, which
then becomes a row with that error. A relative path in a spec is looked up next to the spec file, then
in the current directory.

The runs are overlays x scenarios x grid points x draws x controllers, controller innermost, each a
:class:`vehicle_dcc.sim.batch.RunTask` whose labels are the row's inputs. The draws come from one
``numpy.random.Generator(PCG64(seed))``, axis by axis in spec order, draw by draw, so a seed gives the
same draws whatever else the spec holds; a normal distribution is truncated to its bounds by inverting
its CDF (one uniform number per value, never a rejection loop).
"""
from __future__ import annotations

import difflib
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

from ..errors import ConfigError, VehicleDccError
from ._checks import as_list, fail, mapping, number, resolve_path
from .scenarios import ScenarioCase, scenario_cases

SPEC_KEYS = ("name", "description", "axles", "controllers", "overlays", "calibrate_force_target", "scenarios",
             "parameters")
DISTRIBUTIONS = {"uniform": ("low", "high"), "log-uniform": ("low", "high"), "normal": ("mean", "std", "low", "high")}


@dataclass(frozen=True)
class Axis:
    """One parameter axis: ``paths`` it sets (one, or several for a named factor), how (``scale``)."""

    name: str
    paths: tuple[str, ...]
    scale: bool
    values: tuple[Any, ...] = ()             # grid axes
    distribution: Mapping[str, Any] | None = None   # random axes

    @property
    def column(self) -> str:
        return f"param.{self.name}"

    def apply(self, flat: dict[str, Any], base: Mapping[str, Any], value: Any) -> None:
        for path in self.paths:
            flat[path] = base[path] * value if self.scale else value


@dataclass(frozen=True)
class StudySpec:
    name: str
    description: str
    source: str
    controllers: tuple[str, ...]
    variants: tuple[tuple[str, tuple[str, ...]], ...]   # (variant name, overlay files)
    bases: Mapping[str, Mapping[str, Any]]               # variant name -> its resolved flat configuration
    scenarios: tuple[ScenarioCase, ...]
    grid: tuple[Axis, ...]
    random: tuple[Axis, ...]
    draws: int
    seed: int | None
    calibrate_force_target: bool
    axles: int
    draw_values: tuple[tuple[float, ...], ...] = field(repr=False, default=())

    @property
    def grid_points(self) -> int:
        return math.prod(len(a.values) for a in self.grid)

    def __len__(self) -> int:
        """Runs before duplicates (an HPS run shared by grid points) are merged."""
        return (len(self.variants) * len(self.scenarios) * self.grid_points * max(self.draws, 1)
                * len(self.controllers))

    def tasks(self) -> Iterator[Any]:
        """Every run, lazily, duplicates included (the runner skips a key it has seen)."""
        from .. import __version__  # noqa: PLC0415
        from ..sim.batch import RunTask, _plant_parameter, run_key  # noqa: PLC0415
        from ..model.scenarios import scenario_to_mapping  # noqa: PLC0415

        plant_axes = {a.name for a in (*self.grid, *self.random) if any(_plant_parameter(p) for p in a.paths)}
        random_touches_plant = any(a.name in plant_axes for a in self.random)
        index = 0
        for variant, files in self.variants:
            base = self.bases[variant]
            for case in self.scenarios:
                scenario_doc = scenario_to_mapping(case.scenario)
                for point in itertools.product(*(a.values for a in self.grid)):
                    for draw in range(self.draws) if self.random else (None,):
                        flat = dict(base)
                        values: dict[str, Any] = {}
                        for axis, value in zip(self.grid, point):
                            axis.apply(flat, base, value)
                            values[axis.name] = value
                        if draw is not None:
                            for axis, value in zip(self.random, self.draw_values[draw]):
                                axis.apply(flat, base, value)
                                values[axis.name] = value
                        if self.calibrate_force_target:
                            flat["dcc.force_target_n"] = flat["vehicle.corner_static_mass_kg"] * flat["vehicle.gravity_m_s2"]
                        hps_key = run_key(flat, scenario_doc, "hps")
                        for controller in self.controllers:
                            hps = controller == "hps"
                            labels = {"study": self.name, "version": __version__, "run_index": index,
                                      "controller": controller, "overlay": variant, "overlay_files": ",".join(files),
                                      **case.labels,
                                      "draw": None if hps and not random_touches_plant else draw,
                                      "hps_key": hps_key}
                            for name, value in values.items():
                                # an HPS run does not read a controller's parameter: its row leaves it out
                                labels[f"param.{name}"] = None if hps and name not in plant_axes else value
                            index += 1
                            yield RunTask(controller, flat, case.scenario,
                                          hps_key if hps else run_key(flat, scenario_doc, controller), labels)


def _overlay_path(entry: Any, where: str, spec_dir: Path) -> str:
    from ..params import builtin_overlay  # noqa: PLC0415

    if not isinstance(entry, str) or not entry.strip():
        fail(where, f"{entry!r}: expected a built-in overlay name (ideal_actuator ...) or a parameter file path")
    if "/" not in entry and not entry.endswith((".yaml", ".yml")):
        return str(builtin_overlay(entry))
    path = resolve_path(entry, spec_dir)
    if not path.is_file():
        fail(where, f"{entry!r}: no such parameter file")
    return str(path)


def _variants(raw: Any, spec_dir: Path) -> list[tuple[str, tuple[str, ...]]]:
    if raw is None:
        return [("builtin", ())]
    if isinstance(raw, Mapping):
        if not raw:
            fail("overlays", "an empty axis (give at least one variant)")
        out = []
        for name, files in raw.items():
            files = [] if files is None else files
            if isinstance(files, str):
                files = [files]
            if not isinstance(files, list):
                fail(f"overlays.{name}", f"expected a list of parameter files, got {files!r}")
            out.append((str(name), tuple(_overlay_path(f, f"overlays.{name}", spec_dir) for f in files)))
        return out
    if isinstance(raw, str):
        raw = [raw]
    if not isinstance(raw, list):
        fail("overlays", f"expected a list of parameter files or a mapping of variants, got {raw!r}")
    files = tuple(_overlay_path(f, "overlays", spec_dir) for f in raw)
    return [("+".join(Path(f).stem for f in files) or "builtin", files)]


def _known_path(path: Any, where: str, specs: Mapping[str, Any]) -> str:
    if not isinstance(path, str) or path not in specs:
        close = difflib.get_close_matches(str(path), list(specs), n=1)
        hint = f" (did you mean {close[0]}?)" if close else " (see docs/study-spec.md: section.name of the parameter files)"
        fail(where, f"unknown parameter path {path!r}{hint}")
    return path


def _check_value(bases: Mapping[str, Mapping[str, Any]], axis: Axis, value: Any, where: str) -> Any:
    """``value`` applied alone to every variant's base through the loader; the coerced value."""
    from ..params import config_from_flat  # noqa: PLC0415

    for variant, base in bases.items():
        flat = dict(base)
        try:
            axis.apply(flat, base, value)
        except TypeError:
            fail(where, f"{value!r}: a factor must be a number")
        try:
            config_from_flat(flat, source=where)
        except VehicleDccError as err:
            fail(where, f"{value!r}{f' (overlay {variant})' if len(bases) > 1 else ''}: {err}")
    return value


def _axis(name: str, raw: Any, where: str, specs, bases, *, random: bool) -> Axis:
    if isinstance(raw, Mapping) and "scale" in raw:
        paths = tuple(_known_path(p, f"{where}.scale", specs) for p in as_list(raw["scale"], f"{where}.scale"))
        for p in paths:
            if specs[p].kind is not float:
                fail(f"{where}.scale", f"{p!r} is not a real-valued parameter; a factor scales numbers")
        body = {k: v for k, v in raw.items() if k != "scale"}
        scale = True
    else:
        paths = (_known_path(name, where, specs),)
        body, scale = raw, False
    if random:
        body = mapping(body, where)
        dist = body.get("distribution")
        if dist not in DISTRIBUTIONS:
            fail(f"{where}.distribution", f"{dist!r}: one of {', '.join(DISTRIBUTIONS)}")
        mapping(body, where, ("distribution", *DISTRIBUTIONS[dist]))
        missing = [k for k in DISTRIBUTIONS[dist] if k not in body]
        if missing:
            fail(where, f"a {dist} distribution needs {', '.join(DISTRIBUTIONS[dist])} (missing {', '.join(missing)})")
        numbers = {k: number(body[k], f"{where}.{k}") for k in DISTRIBUTIONS[dist]}
        if not scale and specs[paths[0]].kind is not float:
            fail(where, f"{paths[0]} is not a real-valued parameter; draw a real-valued one")
        if not numbers["low"] < numbers["high"]:
            fail(where, f"low {numbers['low']:g} must be below high {numbers['high']:g}")
        if dist == "log-uniform" and numbers["low"] <= 0.0:
            fail(where, f"low {numbers['low']:g}: a log-uniform distribution needs low > 0")
        if dist == "normal":
            if numbers["std"] <= 0.0:
                fail(f"{where}.std", f"{numbers['std']:g}: must be > 0")
            if not numbers["low"] <= numbers["mean"] <= numbers["high"]:
                fail(f"{where}.mean", f"{numbers['mean']:g}: must lie within [low, high]")
        axis = Axis(name, paths, scale, distribution={"distribution": dist, **numbers})
        for bound in ("low", "high"):
            _check_value(bases, axis, numbers[bound], f"{where}.{bound}")
        return axis
    if isinstance(body, Mapping):
        body = mapping(body, where, ("values", "linspace", "logspace"))
        if len(body) != 1:
            fail(where, "give one of values, linspace: [low, high, count], logspace: [low, high, count]")
        (how, spec), = body.items()
        if how == "values":
            values = as_list(spec, f"{where}.values")
        else:
            if not isinstance(spec, list) or len(spec) != 3:
                fail(f"{where}.{how}", f"{spec!r}: expected [low, high, count]")
            low, high = (number(v, f"{where}.{how}", positive=how == "logspace") for v in spec[:2])
            count = spec[2]
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                fail(f"{where}.{how}", f"count {count!r}: a whole number >= 1 (0 would be an empty axis)")
            if count == 1:
                values = [low]
            elif how == "linspace":
                values = [low + (high - low) * i / (count - 1) for i in range(count)]
            else:
                values = [math.exp(math.log(low) + (math.log(high) - math.log(low)) * i / (count - 1))
                          for i in range(count)]
    else:
        values = as_list(body, where)
    probe = Axis(name, paths, scale)
    checked = []
    for i, value in enumerate(values):
        if scale or specs[paths[0]].kind is float:
            value = number(value, f"{where}[{i}]")
        checked.append(_check_value(bases, probe, value, f"{where}[{i}]"))
    return Axis(name, paths, scale, values=tuple(checked))


def _draw(axis: Axis, rng) -> float:
    d = axis.distribution
    u = rng.random()
    if d["distribution"] == "uniform":
        return d["low"] + (d["high"] - d["low"]) * u
    if d["distribution"] == "log-uniform":
        return math.exp(math.log(d["low"]) + (math.log(d["high"]) - math.log(d["low"])) * u)
    from scipy.special import ndtr, ndtri  # noqa: PLC0415

    a, b = ndtr((d["low"] - d["mean"]) / d["std"]), ndtr((d["high"] - d["mean"]) / d["std"])
    value = d["mean"] + d["std"] * float(ndtri(a + (b - a) * u))
    return min(max(value, d["low"]), d["high"])   # the inverse CDF's last bit may land just outside


def load_spec(path: str | Path) -> StudySpec:
    """Read and validate a spec file (module docstring); every error is one ConfigError line."""
    from ..params import load_yaml  # noqa: PLC0415

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ConfigError(f"study spec {path}: cannot read it ({err.strerror})") from err
    except ValueError as err:
        raise ConfigError(f"study spec {str(path)!r}: {err}") from err
    doc = load_yaml(text, where=f"study spec {path}")
    try:
        return spec_from_mapping(doc, source=str(path), spec_dir=path.parent, default_name=path.stem)
    except ConfigError as err:
        raise ConfigError(f"study spec {path}: {err}") from err


def spec_from_mapping(doc: Any, *, source: str, spec_dir: Path, default_name: str) -> StudySpec:
    """Validate a parsed spec document (module docstring); ``spec_dir`` anchors its relative paths."""
    import numpy as np  # noqa: PLC0415

    from ..params import load_config, parameter_specs  # noqa: PLC0415
    from ..sim.batch import RUN_CONTROLLERS  # noqa: PLC0415

    specs = parameter_specs()
    doc = mapping(doc if doc is not None else {}, "the spec", SPEC_KEYS)
    name = doc.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        fail("name", f"{name!r}: a non-empty text")
    description = doc.get("description", "")
    if not isinstance(description, str):
        fail("description", f"{description!r}: a text")
    axles = doc.get("axles", 3)
    if isinstance(axles, bool) or not isinstance(axles, int):
        fail("axles", f"{axles!r}: a whole number of axles")
    controllers = as_list(doc.get("controllers") if "controllers" in doc else fail("controllers", "missing"),
                        "controllers")
    for c in controllers:
        if c not in RUN_CONTROLLERS:
            fail("controllers", f"{c!r}: one of {', '.join(RUN_CONTROLLERS)}")
    if len(set(controllers)) != len(controllers):
        fail("controllers", f"{controllers}: a controller listed twice")
    calibrate = doc.get("calibrate_force_target", False)
    if not isinstance(calibrate, bool):
        fail("calibrate_force_target", f"{calibrate!r}: true or false")
    variants = _variants(doc.get("overlays"), spec_dir)
    if len({v for v, _ in variants}) != len(variants):
        fail("overlays", "two variants with one name")
    bases = {}
    for variant, files in variants:
        try:
            bases[variant] = load_config(*files, axles=axles).to_flat()
        except ConfigError as err:
            fail(f"overlays ({variant})", str(err))
    period = next(iter(bases.values()))["simulation.control_period_s"]
    scenarios = scenario_cases(doc.get("scenarios"), spec_dir, period)
    names = [c.scenario.name for c in scenarios]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        fail("scenarios", f"scenario {dup!r} listed twice")
    params = mapping(doc.get("parameters") or {}, "parameters", ("grid", "random"))
    grid_raw = mapping(params.get("grid") or {}, "parameters.grid")
    grid = tuple(_axis(str(k), v, f"parameters.grid.{k}", specs, bases, random=False) for k, v in grid_raw.items())
    random_axes: tuple[Axis, ...] = ()
    draws, seed, draw_values = 0, None, ()
    if "random" in params:
        rnd = mapping(params["random"], "parameters.random", ("draws", "seed", "axes"))
        draws, seed = rnd.get("draws"), rnd.get("seed", 1)
        if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
            fail("parameters.random.draws", f"{draws!r}: a whole number >= 1")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            fail("parameters.random.seed", f"{seed!r}: a whole number >= 0")
        axes_raw = mapping(rnd.get("axes") or {}, "parameters.random.axes")
        if not axes_raw:
            fail("parameters.random.axes", "no axis to draw (give at least one)")
        random_axes = tuple(_axis(str(k), v, f"parameters.random.axes.{k}", specs, bases, random=True)
                            for k, v in axes_raw.items())
        rng = np.random.Generator(np.random.PCG64(seed))
        draw_values = tuple(tuple(_draw(a, rng) for a in random_axes) for _ in range(draws))
    names_seen: dict[str, str] = {}
    for axis in (*grid, *random_axes):
        for p in axis.paths:
            if p in names_seen:
                fail("parameters", f"{p} is set by two axes ({names_seen[p]} and {axis.name})")
            names_seen[p] = axis.name
    if calibrate and "dcc.force_target_n" in names_seen:
        fail("calibrate_force_target", "dcc.force_target_n is also an axis; keep one of the two")
    spec = StudySpec(name=name, description=description, source=source, controllers=tuple(controllers),
                     variants=tuple(variants), bases=bases, scenarios=tuple(scenarios), grid=grid,
                     random=random_axes, draws=draws, seed=seed, calibrate_force_target=calibrate, axles=axles,
                     draw_values=draw_values)
    if len(spec) == 0:
        fail("the spec", "expands to no run")
    return spec


__all__ = ["Axis", "DISTRIBUTIONS", "StudySpec", "load_spec", "spec_from_mapping"]
