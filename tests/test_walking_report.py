"""Push-run reports: landings and dF_1 in x and y, eq. (8)'s window error, the paper's layout
with a y column, on a synthetic log of two SSPs (no simulation)."""

import runpy
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from PIL import Image

from diagrams.walking_report import (
    landings,
    plot_paper_layout,
    push_report_lines,
    scaler_report_line,
    walked_dsp_times,
    window_step_error,
)
from systems.gait_phase import LEFT, RIGHT

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
H = 0.01  # log period [s]


def synthetic_log():
    """SSP 1 (left support) 0.2-0.8 s, DSP 0.8-1.0 s (0.2 s), SSP 2 (right support) 1.0-1.6 s,
    DSP after; frozen windows in the last 0.1 s of each SSP, where F_opt leaves F_fix by
    (-0.03, +0.01) m; a lateral push (+y) 0.5-0.7 s."""
    t = np.round(np.arange(0.0, 2.0, H), 6)
    n = len(t)
    phase = np.zeros((n, 9))
    ssp1, ssp2 = (t >= 0.2) & (t < 0.8), (t >= 1.0) & (t < 1.6)
    phase[:, 0] = ssp1 | ssp2
    phase[:, 1] = np.where(t < 1.0, 1.0, 2.0)
    phase[:, 8] = np.where(t < 1.0, LEFT, RIGHT)
    fix = np.zeros((n, 3))
    fix[:, 2] = 0.6
    fix[t < 1.0, :2] = [-0.10, -0.15]  # SSP 1's right foot lands back and outward
    fix[t >= 1.0, :2] = [-0.20, 0.14]
    df = np.zeros((n, 2))
    df[t < 1.0] = [-0.05, -0.02]
    df[t >= 1.0] = [0.01, 0.03]
    frozen = ((t >= 0.7) & (t < 0.8)) | ((t >= 1.5) & (t < 1.6))
    opt = np.zeros((n, 5))
    opt[:, :3] = fix
    opt[frozen, :2] += [-0.03, 0.01]
    status = np.where(frozen, 2.0, 0.0)[:, None]
    force = np.zeros((n, 3))
    force[(t >= 0.5) & (t <= 0.7), 1] = 100.0
    zeros2 = np.zeros((n, 2))
    return {
        "time": t,
        "gait_phase": phase,
        "step_update": fix,
        "optimal_step": opt,
        "stepping_status": status,
        "footstep_displacement": df,
        "dsp_time": np.full((n, 1), 0.2),
        "dsp_scale": np.where(t >= 0.7, 0.33, 0.0)[:, None],
        "force": force,
        "zmp_reference": zeros2,
        "desired_zmp": zeros2,
        "capture_point": zeros2,
        "cp_reference": zeros2,
        "foot_positions": np.zeros((n, 4)),
    }


def test_landings_and_report_lines_give_x_and_y():
    log = synthetic_log()
    rows = landings(log)
    assert [(r["ssp"], r["side"]) for r in rows] == [(1, "right"), (2, "left")]
    np.testing.assert_allclose(rows[0]["planned"], [-0.10, -0.15])
    np.testing.assert_allclose(rows[0]["displacement"], [-0.05, -0.02])
    lines = push_report_lines(log, rows, t_push=0.5)
    assert lines[0] == (
        "  SSP 1 right foot landed at x = -0.100 m, y = -0.150 m; "
        "dF_1 at the end of the SSP x = -0.050 m, y = -0.020 m"
    )
    assert "x = -0.200 m, y = +0.140 m" in lines[1] and "x = +0.010 m, y = +0.030 m" in lines[1]
    assert lines[-1] == "  dF_1 after the push: x -0.050..+0.010 m, y -0.020..+0.030 m"
    # a measured landing (whole body) is printed instead of the planned one
    rows[0]["measured"] = np.array([-0.095, -0.148])
    assert "x = -0.095 m, y = -0.148 m" in push_report_lines(log, rows, 0.5)[0]


def test_window_error_and_dsp_report():
    log = synthetic_log()
    np.testing.assert_allclose(window_step_error(log), [0.03, 0.01], atol=1e-12)
    np.testing.assert_allclose(window_step_error(log, t_from=1.7), [0.0, 0.0])
    walked = walked_dsp_times(log)
    assert len(walked) == 1 and walked[0][0] == 1
    assert walked[0][1] == pytest.approx(0.2, abs=H + 1e-9)
    line = scaler_report_line(log, 0.5, 0.3)
    assert "x = 0.030 m, y = 0.010 m" in line and "largest s 0.33" in line
    assert "commanded 0.200 s" in line and "nominal 0.3 s" in line


def test_paper_layout_has_an_x_and_a_y_column(tmp_path):
    path = plot_paper_layout(synthetic_log(), tmp_path / "p.png", title="synthetic")
    width, height = Image.open(path).size
    assert width > height  # two columns (x, y) over four rows
    assert path.stat().st_size > 20_000


def test_dsp_scaler_example_prints_y_and_the_window(monkeypatch, capsys, tmp_path):
    main = runpy.run_path(str(EXAMPLES / "dsp_scaler_push.py"), run_name="cli")["main"]
    log = synthetic_log()
    rows = landings(log)

    def fake_run_walking(scenario, *, window=None):  # the whole-body walk is not the point
        log["time"] = np.round(np.arange(len(log["time"])) * H + 5.5, 6)  # push at 6.14 s
        return SimpleNamespace(survived=True), log, {"landings": rows}, {}

    for r in rows:
        r["time"] += 5.5
    monkeypatch.setitem(main.__globals__, "run_walking", fake_run_walking)
    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    landed = [line for line in out if "landed at" in line]
    assert len(landed) == 4 and all(" y = " in line for line in landed)  # 2 runs x 2 SSPs
    assert sum("dF_1 after the push" in line and " y " in line for line in out) == 2
    assert sum("window |F_opt - F_fix|" in line for line in out) == 2
