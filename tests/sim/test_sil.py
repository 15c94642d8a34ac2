#!/usr/bin/python3
"""Acceptance tests of the in-process SIL, through wmr-sil's JSON.

  test_sil.py --sil PATH/wmr-sil [--plan-tool PATH/wmr-plan] --config-dir config --work DIR [CASE...]

CASE: scenarios | torque_bound | determinism | agreement (default: all) | plans
(makes the plans the others use, into --plan-dir: the CTest fixture).
Plans come from wmr-plan when it is given and exists, else from the firmware's
synthesised paper plan (builtin:paper), and the test says which.
"""
import argparse
import csv
import json
import math
import os
import struct
import subprocess
import sys

SEED = int(os.environ.get("WMR_TEST_SEED", "20031208"), 0)
TB_DURATION_S = os.environ.get("WMR_TB_DURATION_S", "3.6")  # docs/path.md; "" searches for 1.5 x the limit


class Ctx:
    pass


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise AssertionError("command failed (%d): %s\n%s%s" % (p.returncode, " ".join(cmd), p.stdout, p.stderr))
    return p.stdout


def make_plan(ctx, name, cfg, duration):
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


def sil(ctx, name, cfg, plan, mode, seed=SEED, extra=(), csv=False):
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
    """The plan file carries the time-optimal profile (header flags bit 0, bytes 12..15)."""
    if plan.startswith("builtin:"):
        return False
    with open(plan, "rb") as f:
        head = f.read(16)
    return len(head) == 16 and (struct.unpack("<I", head[12:16])[0] & 1) != 0


def nominal_peak(ctx, cfg, plan):
    s, _ = sil(ctx, "peak", cfg, plan, "off", extra=["--max-time", "0.002", "--quiet"])
    return s["nominal_peak_nm"]


FAILS = []


def check(cond, what):
    print(("  ok    " if cond else "  FAIL  ") + what)
    if not cond:
        FAILS.append(what)


def case_scenarios(ctx):
    print("== scenarios 1 and 2: scaling on, default noise, 5 % uncertainty")
    for scn, ini in (("s1", "default.ini"), ("s2", "load20.ini")):
        cfg = os.path.join(ctx.config_dir, ini)
        plan = make_plan(ctx, scn, cfg, 17)
        modes = ["paper", "online"] + (["time-optimal"] if has_optimal(plan) else [])
        for mode in modes:
            s, text = sil(ctx, "%s_%s" % (scn, mode), cfg, plan, mode)
            print(text)
            tag = "%s/%s" % (scn, mode)
            check(s["outside_limits"] == 0, "%s: no commanded torque outside the limits (%d)" % (tag, s["outside_limits"]))
            check(s["plant_clamp_count"] == 0, "%s: the drives never clamp (%d)" % (tag, s["plant_clamp_count"]))
            check(s["max_cmd_nm"] <= s["tau_max_nm"] and s["min_cmd_nm"] >= s["tau_min_nm"],
                  "%s: commanded torque within [%g, %g]: [%.3f, %.3f]" % (
                      tag, s["tau_min_nm"], s["tau_max_nm"], s["min_cmd_nm"], s["max_cmd_nm"]))
            check(s["reached_done"] and s["fault"] == "NONE", "%s: reached the end of the plan without fault (%s, %s)"
                  % (tag, s["final_state"], s["fault"]))
            check(s["final_position_error_m"] < 0.010, "%s: final position error %.4f m < 10 mm" % (tag, s["final_position_error_m"]))
            check(abs(s["final_error_theta_deg"]) < 1.0, "%s: final heading error %.3f deg < 1 deg" % (tag, s["final_error_theta_deg"]))


def case_torque_bound(ctx):
    print("== torque-bound variant: scaling off saturates and tracks worse than scaling on")
    cfg = os.path.join(ctx.config_dir, "default.ini")
    if TB_DURATION_S:
        T = float(TB_DURATION_S)
    else:
        # a duration whose nominal peak is about 1.5 x the limit: accel terms ~ 1/T^2
        p17 = nominal_peak(ctx, cfg, make_plan(ctx, "tb17", cfg, 17))
        T = 17.0 * math.sqrt(p17 / 45.0)
        for _ in range(4):
            p = nominal_peak(ctx, cfg, make_plan(ctx, "tb", cfg, "%.4f" % T))
            if abs(p - 45.0) < 3.0:
                break
            T *= math.sqrt(p / 45.0)
    plan = make_plan(ctx, "tb", cfg, TB_DURATION_S if TB_DURATION_S else "%.4f" % T)
    peak = nominal_peak(ctx, cfg, plan)
    print("  nominal duration %.3f s, nominal peak %.2f N m" % (T, peak))
    check(peak > 30.0 * 1.2, "torque-bound plan's nominal peak %.2f N m exceeds the limit by > 20 %%" % peak)
    off, text = sil(ctx, "tb_off", cfg, plan, "off")
    print(text)
    check(off["saturation_count"] > 0, "scaling off saturates (%d cycles)" % off["saturation_count"])
    for mode in ["paper", "online"] + (["time-optimal"] if has_optimal(plan) else []):
        on, text = sil(ctx, "tb_" + mode, cfg, plan, mode)
        print(text)
        check(on["plant_clamp_count"] == 0 and on["outside_limits"] == 0,
              "%s: no torque outside the limits (%d, %d)" % (mode, on["plant_clamp_count"], on["outside_limits"]))
        check(on["saturation_count"] < off["saturation_count"],
              "%s saturates less than off (%d < %d)" % (mode, on["saturation_count"], off["saturation_count"]))
        check(on["max_tracking_error_m"] < off["max_tracking_error_m"],
              "%s tracks better than off: max error %.4f m < %.4f m" % (mode, on["max_tracking_error_m"], off["max_tracking_error_m"]))
        check(on["rms_tracking_error_m"] < off["rms_tracking_error_m"],
              "%s tracks better than off: rms error %.4f m < %.4f m" % (mode, on["rms_tracking_error_m"], off["rms_tracking_error_m"]))
        check(on["run_duration_s"] > T, "%s takes longer than the nominal %.2f s: %.3f s" % (mode, T, on["run_duration_s"]))


def case_determinism(ctx):
    print("== the same seed gives the same figures bit for bit")
    cfg = os.path.join(ctx.config_dir, "load20.ini")
    plan = make_plan(ctx, "det", cfg, 17)
    a, _ = sil(ctx, "det_a", cfg, plan, "online", csv=True, extra=["--uncertainty-random"])
    b, _ = sil(ctx, "det_b", cfg, plan, "online", csv=True, extra=["--uncertainty-random"])
    c, _ = sil(ctx, "det_c", cfg, plan, "online", seed=SEED + 1, csv=True, extra=["--uncertainty-random"])
    for d in (a, b, c):
        d.pop("wall_s")
        d.pop("loop_wall_s")
        d.pop("loop_cpu_s")
    check(a == b, "same seed: identical JSON summary (except wall time)")
    with open(os.path.join(ctx.work, "det_a.csv"), "rb") as f:
        ca = f.read()
    with open(os.path.join(ctx.work, "det_b.csv"), "rb") as f:
        cb = f.read()
    with open(os.path.join(ctx.work, "det_c.csv"), "rb") as f:
        cc = f.read()
    check(len(ca) > 1000 and ca == cb, "same seed: identical CSV time series (%d bytes)" % len(ca))
    check(ca != cc and a["final_error_x_m"] != c["final_error_x_m"], "another seed: different noise, different figures")


def case_agreement(ctx):
    print("== the plan's inverse dynamics agree with the independent plant (no noise, no uncertainty)")
    for scn, ini in (("s1", "default.ini"), ("s2", "load20.ini")):
        cfg = os.path.join(ctx.config_dir, ini)
        plan = make_plan(ctx, "agree_" + scn, cfg, 17)
        s, _ = sil(ctx, "agree_" + scn, cfg, plan, "off", csv=True, extra=["--noise", "off", "--uncertainty", "0"])
        ff = fb = 0.0
        with open(os.path.join(ctx.work, "agree_%s.csv" % scn)) as f:
            for row in csv.DictReader(f):
                if int(row["run_state"]) != 1:  # RUNNING
                    continue
                for i in (0, 1):
                    ff = max(ff, abs(float(row["tau_ff_%d_nm" % i])))
                    fb = max(fb, abs(float(row["tau_fb_%d_nm" % i])))
        check(ff > 1.0, "%s: feed-forward peak %.3f N m" % (scn, ff))
        check(fb < 0.02 * ff, "%s: feedback peak %.4f N m < 2 %% of the feed-forward peak" % (scn, fb))
        check(s["max_tracking_error_m"] < 0.001, "%s: max tracking error %.5f m < 1 mm" % (scn, s["max_tracking_error_m"]))
        check(s["final_position_error_m"] < 0.001, "%s: final error %.5f m < 1 mm" % (scn, s["final_position_error_m"]))


def case_plans(ctx):
    print("== plans for the other cases")
    for ini, duration in (("default.ini", 17), ("load20.ini", 17), ("default.ini", TB_DURATION_S or None)):
        if duration is None:
            continue
        cfg = os.path.join(ctx.config_dir, ini)
        stale = os.path.join(ctx.plan_dir, "%s_T%s.bin" % (os.path.splitext(ini)[0], duration))
        if os.path.exists(stale):
            os.remove(stale)  # fresh plans on every run: the planner may have changed
        plan = make_plan(ctx, "", cfg, duration)
        check(plan.startswith("builtin:") or os.path.getsize(plan) > 1000, "plan %s" % plan)


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("--sil", required=True)
    ap.add_argument("--plan-tool", default="")
    ap.add_argument("--config-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--plan-dir", default="", help="where plans are kept and reused (default: WORK)")
    ap.add_argument("cases", nargs="*")
    args = ap.parse_args(argv)
    ctx = Ctx()
    ctx.sil = args.sil
    if args.plan_tool and not os.access(args.plan_tool, os.X_OK):
        # the build has the planner target: a missing binary is a build failure, not a fallback
        print("FAIL: --plan-tool %s is not an executable (build wmr-plan)" % args.plan_tool)
        return 1
    ctx.plan_tool = args.plan_tool
    ctx.config_dir = args.config_dir
    ctx.work = args.work
    ctx.plan_dir = args.plan_dir or args.work
    os.makedirs(ctx.work, exist_ok=True)
    os.makedirs(ctx.plan_dir, exist_ok=True)
    print("random seed: %d (set WMR_TEST_SEED to repeat)" % SEED)
    print("plans: %s" % (ctx.plan_tool or "builtin:paper (wmr-plan not built)"))
    cases = {"scenarios": case_scenarios, "torque_bound": case_torque_bound, "determinism": case_determinism,
             "agreement": case_agreement, "plans": case_plans}
    for name in args.cases or [c for c in cases if c != "plans"]:
        cases[name](ctx)
    if FAILS:
        print("%d check(s) failed" % len(FAILS))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
