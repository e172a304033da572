"""`vehicle-dcc study report`: ratios to the HPS row of the same case, per controller and family; figures;
and the small shipped example spec run end to end in this process."""
from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest

from vehicle_dcc import cli
from vehicle_dcc.errors import ConfigError
from vehicle_dcc.params import default_config_dir
from vehicle_dcc.study.report import report, summary_table
from vehicle_dcc.study.table import TableWriter, flatten_outcome, read_results, iter_rows


def _write(out, rows):
    with TableWriter(out) as writer:
        for labels, metrics in rows:
            writer.add(flatten_outcome(labels, {"key": labels["key"], "error": None, "metrics": metrics}))
        writer.compact()


def _m(ptp, rms, wk, stroke=0.05, power=0.0):
    return {"body_accel_ptp": ptp, "body_accel_rms": rms, "body_accel_wk_rms": wk,
            "stroke_max_excursion_m_worst": stroke, "supply_power_kw_total": power}


def test_ratios_pair_each_run_with_the_hps_row_of_its_case(tmp_path):
    rows = [({"key": "h1", "controller": "hps", "family": "bump", "hps_key": "h1"}, _m(2.0, 1.0, 0.5)),
            ({"key": "h2", "controller": "hps", "family": "bump", "hps_key": "h2"}, _m(4.0, 2.0, 1.0)),
            ({"key": "h3", "controller": "hps", "family": "iso_C", "hps_key": "h3"}, _m(1.0, 1.0, 1.0))]
    # dcc on case 1 halves PTP, on case 2 keeps it, on case 3 raises it by 20 %
    rows += [({"key": "d1", "controller": "dcc", "family": "bump", "hps_key": "h1"}, _m(1.0, 0.5, 0.4)),
             ({"key": "d2", "controller": "dcc", "family": "bump", "hps_key": "h2"}, _m(4.0, 1.0, 0.9)),
             ({"key": "d3", "controller": "dcc", "family": "iso_C", "hps_key": "h3"}, _m(1.2, 0.9, 0.8))]
    out = tmp_path / "t.parquet"
    _write(out, rows)
    header, body = summary_table(list(iter_rows(read_results(out))))
    assert header[:3] == ["controller", "family", "runs"]
    table = {(r[0], r[1]): r[2:] for r in body}
    # bump: PTP ratios 0.5 and 1.0 (median 0.75, worst 1.0), RMS 0.5 and 0.5, W_k 0.8 and 0.9
    assert table[("dcc", "bump")] == ["2", "0.750", "1.000", "0.500", "0.500", "0.850", "0.900"]
    assert table[("dcc", "iso_C")] == ["1", "1.200", "1.200", "0.900", "0.900", "0.800", "0.800"]
    text, written = report(out, plots=tmp_path)
    assert "dcc         bump" in text and written[:2] == [tmp_path / "ratios_box.png", tmp_path / "comfort_scatter.png"]


def test_bad_report_options_are_one_line(tmp_path, capsys):
    out = tmp_path / "t.parquet"
    _write(out, [({"key": "h1", "controller": "hps", "family": "bump", "hps_key": "h1"}, _m(2.0, 1.0, 0.5))])
    for argv, named in ((["--metric", "comfort"], "no metric 'comfort'"), (["--axis", "dcc.stiffness"], "--axis"),
                        (["--metric", "body_accel_rms/mpid"], "NAME/hps")):
        assert cli.main(["study", "report", str(out), *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and named in err[0], err
    assert cli.main(["study", "report", str(tmp_path / "none.parquet")]) == 2
    assert "no such table" in capsys.readouterr().err


def test_the_small_example_study_runs_and_reports(tmp_path, capsys):
    spec = default_config_dir() / "studies" / "obstacles_quick.yaml"
    out = tmp_path / "quick.parquet"
    assert cli.main(["study", str(spec), "--out", str(out), "--workers", "0"]) == 0
    assert "24 runs (0 already in the table, 24 done now, 0 failed)" in capsys.readouterr().out
    assert cli.main(["study", str(spec), "--out", str(out), "--workers", "0"]) == 0   # nothing left to run
    assert "every run is in" in capsys.readouterr().out
    plots = tmp_path / "plots"
    assert cli.main(["study", "report", str(out), "--plots", str(plots)]) == 0
    text = capsys.readouterr().out
    for controller in ("dcc", "mpid"):
        for family in ("bump", "triangle"):
            assert any(line.split()[:3] == [controller, family, "4"] for line in text.splitlines()), text
    rows = list(iter_rows(read_results(out)))
    assert {r["controller"] for r in rows} == {"hps", "mpid", "dcc"} and all(r["error"] is None for r in rows)
    hps = {r["key"]: r for r in rows if r["controller"] == "hps"}
    dcc_bump = [r["metric.body_accel_rms"] / hps[r["hps_key"]]["metric.body_accel_rms"] for r in rows
                if r["controller"] == "dcc" and r["family"] == "bump"]
    line = next(line for line in text.splitlines() if line.split()[:2] == ["dcc", "bump"])
    assert line.split()[5:7] == [f"{np.median(dcc_bump):.3f}", f"{max(dcc_bump):.3f}"]
    for name in ("ratios_box.png", "comfort_scatter.png"):
        image = mpimg.imread(plots / name)[..., :3]
        assert image.shape[0] > 300 and image.std() > 0.05, name   # drawn, not blank
    assert not (plots / "metric_over_axis.png").exists()           # no parameter axis in this study


def test_the_metric_over_a_drawn_axis_is_drawn_and_a_road_input_is_an_axis_too(tmp_path):
    rows = []
    for i, x in enumerate(np.linspace(0.7, 1.3, 12)):
        rows.append(({"key": f"h{i}", "controller": "hps", "family": "bump", "hps_key": f"h{i}", "draw": i,
                      "param.mass": float(x), "speed_km_h": 20.0}, _m(2.0, 1.0, 1.0)))
        rows.append(({"key": f"d{i}", "controller": "dcc", "family": "bump", "hps_key": f"h{i}", "draw": i,
                      "param.mass": float(x), "speed_km_h": 20.0}, _m(2.0, 1.0, float(x))))
    out = tmp_path / "t.parquet"
    _write(out, rows)
    _, written = report(out, plots=tmp_path, metric="body_accel_wk_rms/hps")
    assert tmp_path / "metric_over_axis.png" in written
    image = mpimg.imread(tmp_path / "metric_over_axis.png")[..., :3]
    assert image.std() > 0.05
    (tmp_path / "speed").mkdir()
    _, written = report(out, plots=tmp_path / "speed", metric="body_accel_wk_rms", axis="speed_km_h")
    assert tmp_path / "speed" / "metric_over_axis.png" in written
    with pytest.raises(ConfigError, match="no such parameter axis"):
        report(out, axis="seed")
