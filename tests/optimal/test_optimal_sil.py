"""The time-optimal mode on board, in the in-process SIL, through wmr-sil's JSON (pytest).

  python3 -m pytest tests/optimal/test_optimal_sil.py[::test_CASE] --sil PATH/wmr-sil
                    --plan-tool PATH/wmr-plan --config-dir config --work DIR

CASE:
  acceptance  the torque-bound variant (the paper's path, 0.5 s ramps, 3.6 s
              nominal, docs/path.md) planned and run with config/fast.ini (the
              caps raised above what the nominal plan itself asks): time-optimal
              run >= 15 % shorter than the paper-eta run, no commanded torque
              outside the limits, no step saturation, no drive clamp, final
              position and heading error no worse than the paper-eta run's, run
              time <= 1.06 x the planner's time-optimal duration. With the
              default caps (config/default.ini) the same, except the 15 %: the
              planner's own optimum is only 11.7 % shorter there (printed).
  heavy       the no-load plan on a plant carrying the 20 kg load (run-experiments'
              "tbm"), time-optimal mode, default and fast caps: never a command
              outside the limits, no saturation, no clamp, DONE.
  margin      [control] feedback_margin_nm 0, 1, 2, 3, 5 N m (fast caps): the
              table; each run inside the limits and DONE, without a clipped cycle
              from 1 N m on (0 N m leaves the feedback no room); the default 3 N m
              within 6 % of the planner's optimum; the run time does not fall
              as the margin grows (1 ms tolerance).
Default noise and 5 % modelling uncertainty; WMR_TEST_SEED sets the seed
(default 20031208; tests/conftest.py prints it). Nothing is skipped: a missing
tool or a plan without the time-optimal profile fails.
"""
import json
import os
import subprocess

import pytest

import wmr_tools

TB_DURATION_S = "3.6"  # docs/path.md: nominal peak 44.16 N m, 1.47 x the limit
MARGINS_NM = (0, 1, 2, 3, 5)


@pytest.fixture(scope="session")
def opt_ctx(ctx):
    for tool in (ctx.sil, ctx.plan_tool):
        if not (tool and os.access(tool, os.X_OK)):
            pytest.fail("%r is not built (this test needs wmr-sil and wmr-plan)" % tool)
    return ctx


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, "command failed (%d): %s\n%s%s" % (p.returncode, " ".join(cmd), p.stdout, p.stderr)
    return p.stdout


def plan(ctx, cfg):
    stem = os.path.splitext(os.path.basename(cfg))[0]
    out = os.path.join(ctx.work, "tb_%s.bin" % stem)
    run([ctx.plan_tool, "--config", cfg, "--start", "0,0,0", "--goal", "1.5,7,90", "--ramp", "0.5",
         "--duration", TB_DURATION_S, "--out", out])
    assert wmr_tools.read_plan(out).has_optimal, "%s: the plan carries no time-optimal profile" % out
    return out


def sil(ctx, name, cfg, pl, mode, plant=None):
    j = os.path.join(ctx.work, name + ".json")
    cmd = [ctx.sil, "--config", cfg, "--plan", pl, "--mode", mode, "--seed", str(ctx.seed), "--noise", "default",
           "--uncertainty", "5", "--json", j]
    if plant:
        cmd += ["--plant-config", plant]
    text = run(cmd)
    assert ("seed %d" % ctx.seed) in text, "wmr-sil did not print its seed:\n" + text
    with open(j) as f:
        return json.load(f)


def assert_inside(r, clip_ok=False):
    """DONE without fault, every command inside the limits, no drive clamp (and no step clip unless clip_ok)."""
    assert r["reached_done"] and r["fault"] == "NONE", (r["final_state"], r["fault"])
    assert r["outside_limits"] == 0, "commanded torque outside the limits"
    assert r["tau_min_nm"] <= r["min_cmd_nm"] and r["max_cmd_nm"] <= r["tau_max_nm"], "commands inside the limits"
    if not clip_ok:
        assert r["saturation_count"] == 0, "cycles clipped by the step"
    assert r["plant_clamp_count"] == 0, "demands clamped by the drives"


def line(label, r):
    print("  %-34s run %.3f s  peak %6.3f N m  sat %3d  final (%+.4f, %+.4f) m %+.3f deg  |e| %.2f mm" % (
        label, r["run_duration_s"], r["peak_cmd_nm"], r["saturation_count"], r["final_error_x_m"],
        r["final_error_y_m"], r["final_error_theta_deg"], 1e3 * r["final_position_error_m"]))


@pytest.mark.parametrize("stem,need15", [("fast", True), ("default", False)])
def test_acceptance(opt_ctx, stem, need15):
    """Time-optimal against paper-eta on the torque-bound variant (module docstring: acceptance)."""
    cfg = os.path.join(opt_ctx.config_dir, stem + ".ini")
    pl = plan(opt_ctx, cfg)
    pa = sil(opt_ctx, "acc_%s_paper" % stem, cfg, pl, "paper")
    to = sil(opt_ctx, "acc_%s_time-optimal" % stem, cfg, pl, "time-optimal")
    t_opt = to["duration_optimal_s"]
    print("config/%s.ini, seed %d: planner time-optimal %.3f s, T/eta_paper %.3f s" % (
        stem, opt_ctx.seed, t_opt, pa["scaled_duration_paper_s"]))
    line("paper-eta", pa)
    line("time-optimal", to)
    gain = 1.0 - to["run_duration_s"] / pa["run_duration_s"]
    over = to["run_duration_s"] / t_opt - 1.0
    planner_gain = 1.0 - t_opt / pa["scaled_duration_paper_s"]
    print("  time-optimal run %.1f %% shorter than the paper-eta run (planner's optimum: %.1f %% shorter "
          "than T/eta_paper); %.2f %% over the planner's optimum" % (100 * gain, 100 * planner_gain, 100 * over))
    assert t_opt > 0.0, "the plan has a time-optimal duration"
    assert_inside(to)
    if need15:
        assert gain >= 0.15, "time-optimal run >= 15 % shorter than paper-eta"
    assert over <= 0.06, "run <= 1.06 x the planner's optimum"
    assert to["final_position_error_m"] <= pa["final_position_error_m"]
    assert abs(to["final_error_theta_deg"]) <= abs(pa["final_error_theta_deg"])


@pytest.mark.parametrize("stem", ["default", "fast"])
def test_heavy(opt_ctx, stem):
    """The no-load plan on a plant carrying the 20 kg load, time-optimal mode."""
    cfg = os.path.join(opt_ctx.config_dir, stem + ".ini")
    r = sil(opt_ctx, "heavy_%s" % stem, cfg, plan(opt_ctx, cfg), "time-optimal",
            plant=os.path.join(opt_ctx.config_dir, "load20.ini"))
    line("20 kg plant, %s caps" % stem, r)
    assert_inside(r)


@pytest.fixture(scope="module")
def margin_runs(opt_ctx):
    """{margin: wmr-sil summary} of the feedback_margin_nm sweep (config/fast.ini), and its table."""
    fast = os.path.join(opt_ctx.config_dir, "fast.ini")
    pl = plan(opt_ctx, fast)
    with open(fast) as f:
        base = f.read()
    runs = {}
    print("feedback_margin_nm sweep, config/fast.ini, seed %d" % opt_ctx.seed)
    print("  | margin N m | run s | vs planner optimum | peak command N m | step saturations | final |e| mm "
          "| final theta deg |")
    for m in MARGINS_NM:
        cfg = os.path.join(opt_ctx.work, "fast_margin%d.ini" % m)
        with open(cfg, "w") as f:
            f.write(base + "feedback_margin_nm = %d\n" % m)
        r = runs[m] = sil(opt_ctx, "margin%d" % m, cfg, pl, "time-optimal")
        print("  | %d | %.3f | %+.2f %% | %.3f | %d | %.3f | %+.3f |" % (
            m, r["run_duration_s"], 100 * (r["run_duration_s"] / r["duration_optimal_s"] - 1.0), r["peak_cmd_nm"],
            r["saturation_count"], 1e3 * r["final_position_error_m"], r["final_error_theta_deg"]))
    return runs


@pytest.mark.parametrize("m", MARGINS_NM)
def test_margin(margin_runs, m):
    """Each margin inside the limits and DONE (margin 0 leaves the feedback no room: the step
    clips, its last guard, by design); the default 3 N m within 6 % of the planner's optimum; the
    run time does not fall as the margin grows (1 ms tolerance)."""
    r = margin_runs[m]
    assert r["feedback_margin_nm"] == m, "wmr-sil ran with the margin"
    assert_inside(r, clip_ok=(m == 0))
    if m == 3:
        assert r["run_duration_s"] / r["duration_optimal_s"] - 1.0 <= 0.06, "run <= 1.06 x the planner's optimum"
    k = MARGINS_NM.index(m)
    if k:
        prev = margin_runs[MARGINS_NM[k - 1]]["run_duration_s"]
        assert r["run_duration_s"] >= prev - 1e-3, "not shorter than with the smaller margin"
