"""`make bench`: every speed benchmark of the project, one after the other, printing figures, then one
line per speed target saying whether it is met.

Speed targets live here, not in timed tests: on a shared 2-core machine a timed test flakes.
Ratios are only comparable within one run of this script.

The verdicts are read from the JSON the benchmarks write (docs/data/engine_bench.json, written by this
run's bench_engine.py, with the targets it records) and from docs/data/study_bench.json (bench_study.py,
run by hand: minutes of CPU, so not part of ``make bench``; its line names its date and commit). The
graph's benchmarks (start-up, lockstep, real time) print their own "met" / "not met" beside their figures.
``--targets-only`` prints the verdicts of the JSONs as they are, without running anything.
"""
from __future__ import annotations

import json
import runpy
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

HERE = Path(__file__).resolve().parent
# (script, arguments): the in-process engine against the bare plant kernel (figures to docs/data/engine_bench.json),
# the nodes' start-up with compiled laws; the graph twice, 3 axles with and without recording plus the real-time mode, and
# 6 axles (12 corner processes) in lockstep; the real-time floor of this machine (the graph's data path
# with every node's work taken out) for 3 and 6 axles, to read the real-time figures against.
BENCHMARKS = [("bench_plant.py", []), ("bench_engine.py", ["--json", str(HERE.parent / "docs" / "data" / "engine_bench.json")]),
              ("bench_startup.py", []), ("bench_dds.py", []),
              ("bench_graph.py", ["--record"]),
              ("bench_graph.py", ["--params", str(HERE.parent / "config" / "vehicle_dcc_6axle.yaml"),
                                  "--realtime-duration", "0"]),
              ("bench_rt_floor.py", ["--pipe"]), ("bench_rt_floor.py", ["--responders", "12"]),
              ("bench_bag.py", []), ("bench_plant_state.py", []),
              ("bench_corner.py", ["--mode", "dcc"]), ("bench_corner.py", ["--mode", "servo"])]


DATA = HERE.parent / "docs" / "data"
# The in-process engine's targets (the compiled-laws issue), per profile of engine_bench.json: (what, the
# figure from one profile, the bound from the JSON's "targets" (or this default), the unit). Each holds when
# the figure is at least its bound.
ENGINE_TARGETS: dict[str, tuple[Callable[[dict], float], Callable[[dict], float], str]] = {
    "DCC real-time factor": (lambda p: p["dcc"]["rtf_cpu"], lambda t: t.get("rtf_cpu", {}).get("dcc", 300.0), "x"),
    "DCC over the bare kernel": (lambda p: p["dcc"]["over_kernel"], lambda t: t.get("dcc_over_kernel", 0.75), ""),
    "M-PID real-time factor": (lambda p: p["mpid"]["rtf_cpu"], lambda t: t.get("rtf_cpu", {}).get("mpid", 250.0), "x"),
    "HPS real-time factor": (lambda p: p["hps"]["rtf_cpu"], lambda t: t.get("rtf_cpu", {}).get("hps", 350.0), "x"),
}
STUDY_RATIO_TARGET = 1.8       # 2 Dask workers against 1 (the studies issue)
STUDY_OVERHEAD_TARGET = 0.05   # the engine's wall overhead per run, as a fraction of the run


@dataclass(frozen=True)
class Verdict:
    name: str
    measured: float | None
    bound: float
    unit: str = ""
    at_most: bool = False    # the figure must be at most the bound (else at least)
    source: str = ""

    def holds(self, value: float) -> bool:
        return value <= self.bound if self.at_most else value >= self.bound

    @property
    def verdict(self) -> str:
        if self.measured is None:
            return "not measured"
        return "met" if self.holds(self.measured) else "missed"


def engine_verdicts(bench: dict) -> list[Verdict]:
    """One verdict per target of ENGINE_TARGETS and profile of a loaded engine_bench.json."""
    targets = bench.get("targets", {})
    source = f"engine_bench.json, {bench.get('date', '?')}, commit {bench.get('commit', '?')}"
    out = []
    for profile, figures in bench.get("profiles", {}).items():
        for name, (figure, bound, unit) in ENGINE_TARGETS.items():
            try:
                measured = float(figure(figures))
            except (KeyError, TypeError):
                measured = None
            out.append(Verdict(f"{profile} {name}", measured, float(bound(targets)), unit, source=source))
    return out


def study_verdicts(bench: dict) -> list[Verdict]:
    """The study engine's targets from a loaded study_bench.json (empty if it has none)."""
    if not bench:
        return []
    source = f"study_bench.json, {bench.get('date', '?')}, commit {bench.get('commit', '?')}"
    throughput = bench.get("throughput", {})
    one = throughput.get("one_worker", {})
    return [Verdict("study throughput, 2 workers over 1", throughput.get("ratio"),
                    float(throughput.get("target_ratio", STUDY_RATIO_TARGET)), "x", source=source),
            Verdict("study overhead per run", one.get("overhead_fraction"),
                    float(bench.get("overhead_target_fraction", STUDY_OVERHEAD_TARGET)), at_most=True, source=source)]


def format_verdict(v: Verdict) -> str:
    sign = "<=" if v.at_most else ">="
    figure = "-" if v.measured is None else f"{v.measured:.3g}{v.unit}"
    return f"  {v.verdict:<12} {v.name}: {figure} (target {sign} {v.bound:g}{v.unit}; {v.source})"


def _json(name: str) -> dict:
    path = DATA / name
    return json.loads(path.read_text()) if path.is_file() else {}


def print_verdicts() -> list[Verdict]:
    verdicts = engine_verdicts(_json("engine_bench.json")) + study_verdicts(_json("study_bench.json"))
    print("== speed targets", flush=True)
    for v in verdicts:
        print(format_verdict(v), flush=True)
    met = sum(v.verdict == "met" for v in verdicts)
    print(f"   {met} of {len(verdicts)} met", flush=True)
    return verdicts


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    if argv == ["--targets-only"]:
        print_verdicts()
        return 0
    if argv:
        print(f"run_benchmarks.py: unknown argument {argv[0]!r} (only --targets-only, --help)", file=sys.stderr)
        return 2
    failures = 0
    for name, args in BENCHMARKS:
        path = HERE / name
        if not path.exists():
            print(f"== {name}: missing", flush=True)
            failures += 1
            continue
        print(f"== {name} {' '.join(args)}".rstrip(), flush=True)
        started = time.perf_counter()
        saved_argv = sys.argv
        sys.argv = [str(path), *args]
        try:
            runpy.run_path(str(path), run_name="__main__")
        except SystemExit as stop:
            if stop.code not in (0, None):
                failures += 1
        finally:
            sys.argv = saved_argv
        print(f"   ({time.perf_counter() - started:.1f} s)", flush=True)
    print_verdicts()
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
