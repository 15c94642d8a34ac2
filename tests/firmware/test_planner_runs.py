"""wmr-controller on a real plan of wmr-plan, the paper's scenario, in every
scaling mode against the ideal plant (free-run), checked from its summaries
(pytest): final position error (simulated truth) < 1 mm, no saturation in the
guarded modes, and time-optimal at least 15 % shorter than the paper-eta run.

  python3 -m pytest -s tests/firmware/test_planner_runs.py --plan-tool PATH/wmr-plan
                    --controller PATH/wmr-controller --config config/default.ini --work DIR
"""
import json
import os
import subprocess

import pytest

MODES = ("off", "paper", "paper-exact", "online", "time-optimal")
GUARDED = ("online", "time-optimal")  # the modes that must never saturate


@pytest.fixture(scope="module")
def runs(ctx):
    """{mode: (the finished process, its summary or None)}; one line of figures per run."""
    assert ctx.plan_tool and ctx.controller and ctx.config, "needs --plan-tool, --controller and --config"
    plan = os.path.join(ctx.work, "paper.plan")
    subprocess.run([ctx.plan_tool, "--config", ctx.config, "--out", plan, "--quiet"], check=True)
    out = {}
    for mode in MODES:
        js = os.path.join(ctx.work, f"summary-{mode}.json")
        p = subprocess.run([ctx.controller, "--config", ctx.config, "--plan", plan, "--mode", mode,
                            "--hal", "ideal", "--free-run", "--no-log", "--summary-json", js],
                           capture_output=True, text=True)
        s = None
        if p.returncode == 0:
            with open(js) as f:
                s = json.load(f)
            print(f"{mode:13s} duration {s['run_duration_s']:.3f} s, "
                  f"final error {1e3 * s['final_position_error_true_m']:.4f} mm, "
                  f"saturated cycles {s['saturated_cycles']}, max |tau| {s['max_abs_torque_nm']:.2f} N m")
        out[mode] = (p, s)
    return out


@pytest.mark.parametrize("mode", MODES)
def test_run(runs, mode):
    """The run ends with exit 0 on the goal (< 1 mm, true pose); the guarded modes never saturate."""
    p, s = runs[mode]
    assert p.returncode == 0, f"{mode}: exit {p.returncode}: {p.stderr.strip()}"
    err_mm = 1e3 * s["final_position_error_true_m"]
    assert err_mm < 1.0, f"{mode}: final error {err_mm} mm >= 1 mm"
    if mode in GUARDED:
        assert s["saturated_cycles"] == 0, f"{mode}: {s['saturated_cycles']} saturated cycles"


def test_time_optimal_shorter(runs):
    """The time-optimal run takes at most 0.85 x the paper-eta run's time."""
    paper, opt = runs["paper"][1], runs["time-optimal"][1]
    assert paper and opt, "no paper-eta or no time-optimal run to compare (test_run says why)"
    ratio = opt["run_duration_s"] / paper["run_duration_s"]
    print(f"time-optimal / paper-eta duration = {ratio:.3f}")
    assert ratio <= 0.85, f"time-optimal run only {100 * (1 - ratio):.1f} % shorter than paper-eta"
