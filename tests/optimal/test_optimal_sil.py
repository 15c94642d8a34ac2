#!/usr/bin/python3
"""Issue 8's on-board acceptance in the in-process SIL, through wmr-sil's JSON.

  test_optimal_sil.py --sil PATH/wmr-sil --plan-tool PATH/wmr-plan --config-dir config --work DIR CASE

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
(default 20031208). Nothing is skipped: a missing tool or a plan without the
time-optimal profile fails.
"""
import argparse
import json
import math
import os
import struct
import subprocess
import sys

SEED = int(os.environ.get("WMR_TEST_SEED", "20031208"), 0)
TB_DURATION_S = "3.6"  # docs/path.md: nominal peak 44.16 N m, 1.47 x the limit
FAILS = []


def check(cond, what):
    print(("ok    " if cond else "FAIL  ") + what)
    if not cond:
        FAILS.append(what)


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise AssertionError("command failed (%d): %s\n%s%s" % (p.returncode, " ".join(cmd), p.stdout, p.stderr))
    return p.stdout


class Ctx:
    pass


def plan(ctx, cfg):
    stem = os.path.splitext(os.path.basename(cfg))[0]
    out = os.path.join(ctx.work, "tb_%s.bin" % stem)
    run([ctx.plan_tool, "--config", cfg, "--start", "0,0,0", "--goal", "1.5,7,90", "--ramp", "0.5",
         "--duration", TB_DURATION_S, "--out", out])
    with open(out, "rb") as f:
        head = f.read(16)
    if len(head) < 16 or not (struct.unpack("<I", head[12:16])[0] & 1):
        raise AssertionError("%s: the plan carries no time-optimal profile (header flag HAS_OPTIMAL)" % out)
    return out


def sil(ctx, name, cfg, pl, mode, plant=None):
    j = os.path.join(ctx.work, name + ".json")
    cmd = [ctx.sil, "--config", cfg, "--plan", pl, "--mode", mode, "--seed", str(SEED), "--noise", "default",
           "--uncertainty", "5", "--json", j]
    if plant:
        cmd += ["--plant-config", plant]
    text = run(cmd)
    if ("seed %d" % SEED) not in text:
        raise AssertionError("wmr-sil did not print its seed:\n" + text)
    with open(j) as f:
        return json.load(f)


def inside(r, label, clip_ok=False):
    check(r["reached_done"] and r["fault"] == "NONE", "%s: DONE without fault (%s, %s)" % (label, r["final_state"], r["fault"]))
    check(r["outside_limits"] == 0, "%s: no commanded torque outside the limits (%d)" % (label, r["outside_limits"]))
    check(r["max_cmd_nm"] <= r["tau_max_nm"] and r["min_cmd_nm"] >= r["tau_min_nm"],
          "%s: commands %.3f .. %.3f N m inside %.1f .. %.1f" % (label, r["min_cmd_nm"], r["max_cmd_nm"],
                                                             r["tau_min_nm"], r["tau_max_nm"]))
    if not clip_ok:
        check(r["saturation_count"] == 0, "%s: no cycle clipped by the step (%d)" % (label, r["saturation_count"]))
    check(r["plant_clamp_count"] == 0, "%s: no demand clamped by the drives (%d)" % (label, r["plant_clamp_count"]))


def line(label, r):
    print("  %-34s run %.3f s  peak %6.3f N m  sat %3d  final (%+.4f, %+.4f) m %+.3f deg  |e| %.2f mm" % (
        label, r["run_duration_s"], r["peak_cmd_nm"], r["saturation_count"], r["final_error_x_m"],
        r["final_error_y_m"], r["final_error_theta_deg"], 1e3 * r["final_position_error_m"]))


def case_acceptance(ctx):
    for stem, need15 in (("fast", True), ("default", False)):
        cfg = os.path.join(ctx.config_dir, stem + ".ini")
        pl = plan(ctx, cfg)
        pa = sil(ctx, "acc_%s_paper" % stem, cfg, pl, "paper")
        to = sil(ctx, "acc_%s_time-optimal" % stem, cfg, pl, "time-optimal")
        t_opt = to["duration_optimal_s"]
        print("config/%s.ini, seed %d: planner time-optimal %.3f s, T/eta_paper %.3f s" % (
            stem, SEED, t_opt, pa["scaled_duration_paper_s"]))
        line("paper-eta", pa)
        line("time-optimal", to)
        gain = 1.0 - to["run_duration_s"] / pa["run_duration_s"]
        over = to["run_duration_s"] / t_opt - 1.0
        planner_gain = 1.0 - t_opt / pa["scaled_duration_paper_s"]
        print("  time-optimal run %.1f %% shorter than the paper-eta run (planner's optimum: %.1f %% shorter "
              "than T/eta_paper); %.2f %% over the planner's optimum" % (100 * gain, 100 * planner_gain, 100 * over))
        check(t_opt > 0.0, "%s: the plan has a time-optimal duration (%.3f s)" % (stem, t_opt))
        inside(to, stem + " time-optimal")
        if need15:
            check(gain >= 0.15, "%s: time-optimal run >= 15 %% shorter than paper-eta (%.1f %%)" % (stem, 100 * gain))
        check(over <= 0.06, "%s: run <= 1.06 x planner optimum (+%.2f %%)" % (stem, 100 * over))
        check(to["final_position_error_m"] <= pa["final_position_error_m"],
              "%s: final position error %.3f mm <= paper-eta's %.3f mm" % (
                  stem, 1e3 * to["final_position_error_m"], 1e3 * pa["final_position_error_m"]))
        check(abs(to["final_error_theta_deg"]) <= abs(pa["final_error_theta_deg"]),
              "%s: final heading error %.3f deg <= paper-eta's %.3f deg" % (
                  stem, abs(to["final_error_theta_deg"]), abs(pa["final_error_theta_deg"])))


def case_heavy(ctx):
    load = os.path.join(ctx.config_dir, "load20.ini")
    for stem in ("default", "fast"):
        cfg = os.path.join(ctx.config_dir, stem + ".ini")
        pl = plan(ctx, cfg)
        r = sil(ctx, "heavy_%s" % stem, cfg, pl, "time-optimal", plant=load)
        line("20 kg plant, %s caps" % stem, r)
        inside(r, "heavy %s" % stem)


def case_margin(ctx):
    fast = os.path.join(ctx.config_dir, "fast.ini")
    pl = plan(ctx, fast)
    with open(fast) as f:
        base = f.read()
    prev = None
    print("feedback_margin_nm sweep, config/fast.ini, seed %d" % SEED)
    print("  | margin N m | run s | vs planner optimum | peak command N m | step saturations | final |e| mm | final theta deg |")
    for m in (0, 1, 2, 3, 5):
        cfg = os.path.join(ctx.work, "fast_margin%d.ini" % m)
        with open(cfg, "w") as f:
            f.write(base + "feedback_margin_nm = %d\n" % m)
        r = sil(ctx, "margin%d" % m, cfg, pl, "time-optimal")
        over = r["run_duration_s"] / r["duration_optimal_s"] - 1.0
        print("  | %d | %.3f | %+.2f %% | %.3f | %d | %.3f | %+.3f |" % (
            m, r["run_duration_s"], 100 * over, r["peak_cmd_nm"], r["saturation_count"],
            1e3 * r["final_position_error_m"], r["final_error_theta_deg"]))
        check(r["feedback_margin_nm"] == m, "margin %d: wmr-sil ran with it (%g)" % (m, r["feedback_margin_nm"]))
        # margin 0 leaves the feedback no room: the step clips (its last guard), by design
        inside(r, "margin %d" % m, clip_ok=(m == 0))
        if m == 3:
            check(over <= 0.06, "margin 3 (default): run <= 1.06 x planner optimum (+%.2f %%)" % (100 * over))
        if prev is not None:
            check(r["run_duration_s"] >= prev - 1e-3, "margin %d: run %.3f s not shorter than with the smaller margin (%.3f s)" % (
                m, r["run_duration_s"], prev))
        prev = r["run_duration_s"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sil", required=True)
    ap.add_argument("--plan-tool", required=True)
    ap.add_argument("--config-dir", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("case", choices=["acceptance", "heavy", "margin"])
    a = ap.parse_args()
    ctx = Ctx()
    ctx.sil, ctx.plan_tool, ctx.config_dir, ctx.work = a.sil, a.plan_tool, a.config_dir, a.work
    for tool in (ctx.sil, ctx.plan_tool):
        if not (tool and os.access(tool, os.X_OK)):
            print("FAIL  %r is not built (this test needs wmr-sil and wmr-plan)" % tool)
            return 1
    os.makedirs(ctx.work, exist_ok=True)
    print("seed %d (WMR_TEST_SEED)" % SEED)
    {"acceptance": case_acceptance, "heavy": case_heavy, "margin": case_margin}[a.case](ctx)
    if FAILS:
        print("%d check(s) failed" % len(FAILS))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
