"""Acceptance tests of the in-process SIL, through wmr-sil's JSON (pytest).

  python3 -m pytest tests/sim/test_sil.py[::test_CASE] --sil PATH/wmr-sil [--plan-tool PATH/wmr-plan]
                    --config-dir config --work DIR [--plan-dir DIR]

CASE: scenarios | torque_bound | determinism | agreement | plans (makes the
plans the others use, into --plan-dir: the CTest fixture sil_plans). Plans
come from wmr-plan when it is given, else from the firmware's synthesised
paper plan (builtin:paper), and the test says which. The seed is
WMR_TEST_SEED (tests/conftest.py prints it).
"""
import csv
import json
import math
import os
import subprocess

import pytest

import wmr_tools

MODES = ("paper", "online", "time-optimal")


@pytest.fixture(scope="session")
def sil_ctx(ctx):
    if ctx.plan_tool and not os.access(ctx.plan_tool, os.X_OK):
        # the build has the planner target: a missing binary is a build failure, not a fallback
        pytest.fail("--plan-tool %s is not an executable (build wmr-plan)" % ctx.plan_tool)
    print("plans: %s" % (ctx.plan_tool or "builtin:paper (wmr-plan not built)"))
    return ctx


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.returncode == 0, "command failed (%d): %s\n%s%s" % (p.returncode, " ".join(cmd), p.stdout, p.stderr)
    return p.stdout


def make_plan(ctx, cfg, duration):
    """The plan of the paper's path for cfg and a nominal duration. Plans are
    kept in ctx.plan_dir by (configuration, duration) and reused: the CTest
    fixture sil_plans makes the common ones once (planning dominates the run
    time under the sanitizers)."""
    if not ctx.plan_tool:
        return "builtin:paper:%s" % duration
    stem = os.path.splitext(os.path.basename(cfg))[0]
    out = os.path.join(ctx.plan_dir, "%s_T%s.bin" % (stem, duration))
    if not os.path.exists(out):
        run([ctx.plan_tool, "--config", cfg, "--start", "0,0,0", "--goal", "1.5,7,90", "--ramp", "0.5",
             "--duration", str(duration), "--out", out])
    return out


def sil(ctx, name, cfg, plan, mode, seed=None, extra=(), csv=False):
    seed = ctx.seed if seed is None else seed
    j = os.path.join(ctx.work, name + ".json")
    cmd = [ctx.sil, "--config", cfg, "--plan", plan, "--mode", mode, "--seed", str(seed),
           "--noise", "default", "--uncertainty", "5", "--json", j]
    if csv:
        cmd += ["--csv", os.path.join(ctx.work, name + ".csv")]
    cmd += list(extra)
    text = run(cmd)
    assert ("seed %d" % seed) in text, "wmr-sil did not print its seed:\n" + text
    with open(j) as f:
        return json.load(f), text


def has_optimal(plan):
    """The plan file carries the time-optimal profile (docs/plan-format.md, flags)."""
    return not plan.startswith("builtin:") and wmr_tools.read_plan(plan).has_optimal


def need_mode(plan, mode):
    if mode == "time-optimal" and not has_optimal(plan):
        pytest.skip("%s has no time-optimal profile" % plan)


def nominal_peak(ctx, cfg, plan):
    s, _ = sil(ctx, "peak", cfg, plan, "off", extra=["--max-time", "0.002", "--quiet"])
    return s["nominal_peak_nm"]


SCENARIOS = (("s1", "default.ini"), ("s2", "load20.ini"))


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scn,ini", SCENARIOS)
def test_scenarios(sil_ctx, scn, ini, mode):
    """Scenarios 1 and 2, scaling on, default noise, 5 % uncertainty: inside the limits, DONE, on the goal."""
    cfg = os.path.join(sil_ctx.config_dir, ini)
    plan = make_plan(sil_ctx, cfg, 17)
    need_mode(plan, mode)
    s, text = sil(sil_ctx, "%s_%s" % (scn, mode), cfg, plan, mode)
    print(text)
    assert s["outside_limits"] == 0, "commanded torque outside the limits"
    assert s["plant_clamp_count"] == 0, "the drives clamp"
    assert s["tau_min_nm"] <= s["min_cmd_nm"] and s["max_cmd_nm"] <= s["tau_max_nm"], "commanded torque"
    assert s["reached_done"] and s["fault"] == "NONE", (s["final_state"], s["fault"])
    assert s["final_position_error_m"] < 0.010
    assert abs(s["final_error_theta_deg"]) < 1.0


@pytest.fixture(scope="module")
def torque_bound(sil_ctx):
    """(cfg, plan, T, nominal peak, the scaling-off run) of the weak-motor robot on the paper's
    17 s run: its drives' torque binds first (config/weak.ini, docs/experiments.md)."""
    cfg = os.path.join(sil_ctx.config_dir, "weak.ini")
    plan = make_plan(sil_ctx, cfg, 17)
    peak = nominal_peak(sil_ctx, cfg, plan)
    print("  nominal duration 17 s, nominal peak %.3f N m" % peak)
    off, text = sil(sil_ctx, "tb_off", cfg, plan, "off")
    print(text)
    return cfg, plan, 17.0, peak, off


@pytest.mark.parametrize("mode", ("off",) + MODES)
def test_torque_bound(sil_ctx, torque_bound, mode):
    """Weak motors: scaling off saturates; each scaling mode stays inside the limits, saturates
    less, tracks better and takes longer than the nominal duration (time-optimal: near the planner's
    optimum, shorter); on the slipping plant every
    run is drivable (no slip beyond 5 mm, no lift, no tip-over)."""
    cfg, plan, T, peak, off = torque_bound
    tau_max = off["tau_max_nm"]
    if mode == "off":
        assert peak > tau_max * 1.1, "the nominal peak exceeds the limit by > 10 %"
        assert off["saturation_count"] > 0, "scaling off saturates"
        return
    need_mode(plan, mode)
    on, text = sil(sil_ctx, "tb_" + mode, cfg, plan, mode)
    print(text)
    assert on["plant_clamp_count"] == 0 and on["outside_limits"] == 0, "torque outside the limits"
    assert on["saturation_count"] < off["saturation_count"]
    assert on["max_tracking_error_m"] < off["max_tracking_error_m"]
    assert on["rms_tracking_error_m"] < off["rms_tracking_error_m"]
    if mode == "time-optimal":  # faster than the nominal law, within 5 % of the planner's optimum
        assert on["duration_optimal_s"] < on["run_duration_s"] < 1.05 * on["duration_optimal_s"]
    else:
        assert on["run_duration_s"] > T
    assert max(on["slip_distance_m"]) <= 0.005 and sum(on["lift_events"]) == 0 and not on["tipped"]


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


def test_determinism(sil_ctx):
    """The same seed gives the same figures bit for bit; another seed others."""
    ctx = sil_ctx
    cfg = os.path.join(ctx.config_dir, "load20.ini")
    plan = make_plan(ctx, cfg, 17)
    rand = ["--uncertainty-random"]
    a, _ = sil(ctx, "det_a", cfg, plan, "online", csv=True, extra=rand)
    b, _ = sil(ctx, "det_b", cfg, plan, "online", csv=True, extra=rand)
    c, _ = sil(ctx, "det_c", cfg, plan, "online", seed=ctx.seed + 1, csv=True, extra=rand)
    for d in (a, b, c):
        for wall in ("wall_s", "loop_wall_s", "loop_cpu_s"):
            d.pop(wall)
    assert a == b, "same seed: identical JSON summary (except wall time)"
    ca, cb, cc = (read_bytes(os.path.join(ctx.work, "det_%s.csv" % k)) for k in "abc")
    assert len(ca) > 1000 and ca == cb, "same seed: identical CSV time series"
    assert ca != cc and a["final_error_x_m"] != c["final_error_x_m"], "another seed: different figures"


def torque_peaks(path):
    """The largest |feed-forward| and |feedback| torque of a wmr-sil CSV while RUNNING."""
    ff = fb = 0.0
    with open(path) as f:
        for row in csv.DictReader(f):
            if int(row["run_state"]) != 1:  # RUNNING
                continue
            for i in (0, 1):
                ff = max(ff, abs(float(row["tau_ff_%d_nm" % i])))
                fb = max(fb, abs(float(row["tau_fb_%d_nm" % i])))
    return ff, fb


@pytest.mark.parametrize("scn,ini", SCENARIOS)
def test_agreement(sil_ctx, scn, ini):
    """The plan's inverse dynamics agree with the independent plant (no noise, no uncertainty)."""
    cfg = os.path.join(sil_ctx.config_dir, ini)
    plan = make_plan(sil_ctx, cfg, 17)
    s, _ = sil(sil_ctx, "agree_" + scn, cfg, plan, "off", csv=True, extra=["--noise", "off", "--uncertainty", "0"])
    ff, fb = torque_peaks(os.path.join(sil_ctx.work, "agree_%s.csv" % scn))
    print("%s: feed-forward peak %.3f N m, feedback peak %.4f N m" % (scn, ff, fb))
    assert ff > 1.0
    assert fb < 0.02 * ff, "feedback peak < 2 % of the feed-forward peak"
    assert s["max_tracking_error_m"] < 0.001
    assert s["final_position_error_m"] < 0.001


PLANS = [("default.ini", 17), ("load20.ini", 17), ("weak.ini", 17)]


@pytest.mark.parametrize("ini,duration", PLANS)
def test_plans(sil_ctx, ini, duration):
    """Fresh plans for the other cases (the planner may have changed since the last run)."""
    cfg = os.path.join(sil_ctx.config_dir, ini)
    stale = os.path.join(sil_ctx.plan_dir, "%s_T%s.bin" % (os.path.splitext(ini)[0], duration))
    if os.path.exists(stale):
        os.remove(stale)
    plan = make_plan(sil_ctx, cfg, duration)
    assert plan.startswith("builtin:") or os.path.getsize(plan) > 1000
    if not plan.startswith("builtin:"):
        wmr_tools.read_plan(plan)
