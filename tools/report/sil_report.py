#!/usr/bin/python3
"""Report of the SIL experiments (section 6 of Kim & Moon 2003).

Reads the manifest written by tools/sil/run-experiments (runs.json: for each
run its name, scenario, mode and the wmr-sil JSON summary and CSV time
series), and writes into --out:

  report.md          our figures beside the paper's, every run with the
                     plant's contact figures (is it drivable?), the
                     weak-motor robot (scaling off vs each mode), the
                     slippery floor, time-optimal motion
  fig_*.png          velocity reference vs tracked, torques with the limits,
                     path reference vs tracked (the paper's Figs. 6-9)

Usage: sil_report.py --manifest OUT/runs.json --out OUT
Needs numpy and matplotlib (Debian's python3-numpy, python3-matplotlib).
"""
import argparse
import json
import math
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python"))
import wmr_tools  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import campaign_report  # noqa: E402

# The paper's printed figures (section 6; NOTES.md: the "scaler" is eta^2).
PAPER = {
    "s1": {"peak_nm": 35.84, "scaler": 0.84, "duration_s": 18.58, "err": (0.015, 0.005, 0.0)},
    "s2": {"peak_nm": 40.92, "scaler": 0.73, "duration_s": None, "err": (-0.020, 0.011, 0.0)},
}
SCENARIO_TITLE = {
    "s1": "Scenario 1: no load, 17 s nominal",
    "s2": "Scenario 2: 20 kg load, 17 s nominal",
    "w1": "Weak motors (config/weak.ini), 17 s nominal: the torque binds first",
    "f1": "Slippery floor (0.3), the scenario-1 plan made for 0.8",
    "f2": "Slippery floor (0.3), the plan made for it (config/slippery.ini)",
}
MODE_ORDER = {"off": 0, "paper": 1, "paper-exact": 1.5, "online": 2, "time-optimal": 3}


def plan_profiles(path):
    """(s_m, sdot_nominal_m_s, sdot_opt_m_s) arrays of a plan file, or None for a
    synthesised plan or a plan without the profile. wmr_tools.PlanError for a
    file that is not a plan (docs/plan-format.md)."""
    if not path or path.startswith("builtin:") or not os.path.exists(path):
        return None
    plan = wmr_tools.read_plan(path)
    if not plan.has_optimal:
        return None
    a = np.frombuffer(plan.sample_bytes(), dtype="<f8").reshape(plan.header.sample_count, -1)
    col = wmr_tools.PLAN_SAMPLE_FIELDS.index
    return a[:, col("s_m")], a[:, col("sdot_nominal_m_s")], a[:, col("sdot_opt_m_s")]


def plan_summary(path):
    """The planner's JSON summary beside a plan file (plans/NAME.json), or None."""
    if not path or path.startswith("builtin:"):
        return None
    j = os.path.splitext(path)[0] + ".json"
    if not os.path.exists(j):
        return None
    with open(j) as f:
        return json.load(f)


def fig_sdot(runs, prof, title, path):
    """sdot(s) of each run's scaling and the planner's profiles."""
    fig, ax = plt.subplots(figsize=(9, 5))
    if prof is not None:
        s_m, v_nom, v_opt = prof
        ax.plot(s_m, v_nom, color="0.6", lw=1.0, ls="--", label="plan: nominal sdot(s)")
        ax.plot(s_m, v_opt, "k", lw=2.0, alpha=0.5, label="planner: time-optimal sdot_opt(s)")
    for k, (label, d) in enumerate(runs):
        run = d["run_state"] < 2.5  # IDLE/RUNNING/STOPPING (DONE = 3)
        ax.plot(d["s_m"][run], d["sdot_m_s"][run], "C%d" % k, lw=1.1, ls="--" if label == "paper-exact" else "-",
                label="SIL: scaling %s" % label)
    ax.set_xlabel("path length s [m]")
    ax.set_ylabel("path speed sdot [m/s]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", fontsize=8, ncol=2)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_csv(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    return data


def fmt(v, spec=".3f"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, spec)


def err_triplet(x, y, th_deg):
    return "(%+.4f m, %+.4f m, %+.2f deg)" % (x, y, th_deg)


def fig_velocity(d, title, path):
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(d["t_s"], d["ref_v_m_s"], "k--", lw=1.5, label="reference")
    ax[0].plot(d["t_s"], d["true_v_m_s"], "C0", lw=1, label="tracked (true plant)")
    ax[0].plot(d["t_s"], d["est_v_m_s"], "C1", lw=0.6, alpha=0.7, label="estimate (encoders)")
    ax[0].set_ylabel("forward speed v_y [m/s]")
    ax[0].legend(loc="best", fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].plot(d["t_s"], d["ref_w_rad_s"], "k--", lw=1.5, label="reference")
    ax[1].plot(d["t_s"], d["true_w_rad_s"], "C0", lw=1, label="tracked (true plant)")
    ax[1].set_ylabel("yaw rate w_z [rad/s]")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(loc="best", fontsize=8)
    ax[1].grid(alpha=0.3)
    fig.suptitle(title + ": velocity reference and tracking")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_torques(d, title, path, tau_min, tau_max):
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, name in ((0, "right (wheel 1)"), (1, "left (wheel 2)")):
        a = ax[i]
        a.plot(d["t_s"], d["tau_cmd_%d_nm" % i], "C0", lw=1, label="commanded")
        a.plot(d["t_s"], d["tau_ff_%d_nm" % i], "C1--", lw=1, label="feed-forward")
        a.plot(d["t_s"], d["tau_fb_%d_nm" % i], "C2", lw=0.6, alpha=0.8, label="feedback")
        a.axhline(tau_max, color="r", lw=1.2, ls=":", label="limits")
        a.axhline(tau_min, color="r", lw=1.2, ls=":")
        lo = min(tau_min, float(np.min(d["tau_cmd_%d_nm" % i])))
        hi = max(tau_max, float(np.max(d["tau_cmd_%d_nm" % i])))
        a.set_ylim(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo))
        a.set_ylabel("motor torque %s [N m]" % name, fontsize=8)
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize=7, ncol=4)
    ax[1].set_xlabel("t [s]")
    fig.suptitle(title + ": drive torques and limits")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_path(runs, title, path):
    """runs: list of (label, data). Left: the path in F; right: the tracking error over time."""
    fig, (ax, ae) = plt.subplots(1, 2, figsize=(11, 6), gridspec_kw={"width_ratios": [1, 1.3]})
    d0 = runs[0][1]
    ax.plot(d0["ref_x_m"], d0["ref_y_m"], "k--", lw=2, label="reference")
    for k, (label, d) in enumerate(runs):
        ax.plot(d["true_x_m"], d["true_y_m"], "C%d" % k, lw=1, label="tracked: " + label)
        e = np.hypot(d["true_x_m"] - d["ref_x_m"], d["true_y_m"] - d["ref_y_m"]) * 1000.0
        ae.plot(d["t_s"], e, "C%d" % k, lw=1, label=label)
    ax.plot(d0["ref_x_m"][0], d0["ref_y_m"][0], "go", label="start")
    ax.plot(d0["ref_x_m"][-1], d0["ref_y_m"][-1], "rs", label="goal")
    ax.set_xlabel("x in F [m]")
    ax.set_ylabel("y in F [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("path reference and tracked (true plant)", fontsize=10)
    ae.set_xlabel("t [s]")
    ae.set_ylabel("|true position - reference position| [mm]")
    ae.grid(alpha=0.3)
    ae.legend(loc="best", fontsize=8)
    ae.set_title("position tracking error", fontsize=10)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig_compare_torque(runs, title, path, tau_min, tau_max):
    fig, ax = plt.subplots(len(runs), 1, figsize=(8, 2.2 * len(runs) + 1), sharex=True, squeeze=False)
    for k, (label, d) in enumerate(runs):
        a = ax[k][0]
        a.plot(d["t_s"], d["tau_cmd_0_nm"], "C0", lw=1, label="right")
        a.plot(d["t_s"], d["tau_cmd_1_nm"], "C3", lw=1, label="left")
        a.axhline(tau_max, color="r", lw=1.2, ls=":")
        a.axhline(tau_min, color="r", lw=1.2, ls=":")
        a.set_ylabel("[N m]")
        a.set_title("scaling %s" % label, fontsize=9)
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize=7)
    ax[-1][0].set_xlabel("t [s]")
    fig.suptitle(title + ": commanded torque per scaling mode (limits dotted)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def time_optimal_section(w, runs, find, base, out):
    """The time-optimal mode (docs/time-optimal.md): the four durations (planner
    and SIL run) side by side, the acceptance figures, and a plot of sdot(s) per scaling. Returns the figures."""
    figs = []
    scns = [scn for scn in ("s1", "w1") if find(scn, "time-optimal")]
    if not scns:
        return figs
    w("## Time-optimal motion: nominal, paper eta, exact eta, time-optimal")
    w("")
    w("Planner: `wmr-plan`'s durations and peak feed-forward torques of the plan (T, T/eta_paper,")
    w("T/eta_exact, the TOPP profile's duration, full limits). SIL run: `wmr-sil` with scaling off")
    w("(the nominal time law), paper (eta_paper), paper-exact (eta_exact) and time-optimal (the")
    w("plan's sdot_opt followed on board, the online guard and a feedback margin of %s N m on top)."
      % fmt(find(scns[0], "time-optimal")["s"].get("feedback_margin_nm"), "g"))
    w("On s1 the floor's grip binds the profile (the friction circle, docs/model.md \"Contacts\"),")
    w("on w1 the motors' torque and their torque-speed line.")
    w("")
    cols = (("nominal", "off", "duration_nominal_s", "peak_torque_nm"),
            ("paper eta", "paper", "duration_paper_s", "peak_torque_paper_nm"),
            ("exact eta", "paper-exact", "duration_exact_s", "peak_torque_exact_nm"),
            ("time-optimal", "time-optimal", "duration_optimal_s", "peak_torque_optimal_nm"))
    for scn in scns:
        ref = find(scn, "time-optimal")
        ps = plan_summary(ref.get("plan"))
        w("### %s" % SCENARIO_TITLE[scn])
        w("")
        w("| | " + " | ".join(c[0] for c in cols) + " |")
        w("|---|---|---|---|---|")
        if ps is not None:
            def pk(v):
                return max(abs(x) for x in v) if isinstance(v, list) else abs(v)
            w("| planner: duration | " + " | ".join("%.3f s" % ps[c[2]] for c in cols) + " |")
            w("| planner: peak feed-forward | " + " | ".join("%.2f N m" % pk(ps[c[3]]) for c in cols) + " |")
        cells = {k: [] for k in ("run", "peak", "sat", "err", "contact")}
        for c in cols:
            r = find(scn, c[1])
            if r is None:
                for k in cells:
                    cells[k].append("(not run)")
                continue
            s = r["s"]
            cells["run"].append("%.3f s" % s["run_duration_s"])
            cells["peak"].append("%.2f N m" % s["peak_cmd_nm"])
            cells["sat"].append("%d / %d" % (s["saturation_count"], s["outside_limits"]))
            cells["err"].append("%.2f mm, %+.3f deg" % (1e3 * s["final_position_error_m"], s["final_error_theta_deg"]))
            cells["contact"].append("%.0f N, %.3f" % (s.get("min_normal_force_n", float("nan")),
                                                     max(s.get("peak_friction_used", [float("nan")]))))
        w("| SIL run: duration | " + " | ".join(cells["run"]) + " |")
        w("| SIL run: peak commanded | " + " | ".join(cells["peak"]) + " |")
        w("| SIL run: clipped cycles / outside limits | " + " | ".join(cells["sat"]) + " |")
        w("| SIL run: final error | " + " | ".join(cells["err"]) + " |")
        w("| SIL run: least normal force, friction used | " + " | ".join(cells["contact"]) + " |")
        w("")
        to, pa = ref["s"], find(scn, "paper")
        if pa is not None and to.get("duration_optimal_s", 0) > 0:
            pa = pa["s"]
            w("Time-optimal run %.1f %% shorter than the paper-eta run (the target is >= 15 %%), %.2f %% longer"
              % (100 * (1 - to["run_duration_s"] / pa["run_duration_s"]),
                 100 * (to["run_duration_s"] / to["duration_optimal_s"] - 1)))
            w("than the planner's time-optimal %.3f s (<= 6 %%); final error %.2f mm / %.3f deg vs paper-eta's"
              % (to["duration_optimal_s"], 1e3 * to["final_position_error_m"], abs(to["final_error_theta_deg"])))
            w("%.2f mm / %.3f deg." % (1e3 * pa["final_position_error_m"], abs(pa["final_error_theta_deg"])))
            w("")
        dl = [(r["mode"], load_csv(r["csv"])) for r in sorted(
            [r for r in runs if r["scenario"] == scn and r["csv"]], key=lambda r: MODE_ORDER.get(r["mode"], 9))]
        if dl:
            f = "fig_%s_sdot.png" % scn
            fig_sdot(dl, plan_profiles(ref.get("plan")), SCENARIO_TITLE[scn] + ": sdot(s) per scaling",
                     os.path.join(out, f))
            figs.append((SCENARIO_TITLE[scn] + ": path speed sdot(s) per scaling and the planner's sdot_opt(s)", f))
    return figs


def drivable(r):
    """The plant's verdict on a run (docs/experiments.md, "Drivable"): no lift, no tip-over,
    friction used within the floor the plan was made for less its margin (the planner's
    summary beside the plan; without it the plant's floor itself), slip <= 5 mm."""
    s, ps = r["s"], plan_summary(r.get("plan"))
    mu, margin = (ps["friction_coeff"], ps["friction_margin"]) if ps else (s["floor_friction"], 0.0)
    slip_mm = 1e3 * max(s["slip_distance_m"])
    used = max(s["peak_friction_used"])
    lifts = sum(s["lift_events"])
    if s["tipped"]:
        return "no: tipped over"
    if lifts:
        return "no: %d lift-offs" % lifts
    elsewhere = " (a plan made for %.2f on %.2f)" % (mu, s["floor_friction"]) if mu != s["floor_friction"] else ""
    if slip_mm > 5.0:
        return "no: slips %.0f mm%s" % (slip_mm, elsewhere)
    if used > mu - margin:
        return "no: asks %.3f of the floor, more than %.2f - %.2f%s" % (used, mu, margin, elsewhere)
    return "yes"


def drivable_section(w, runs):
    w("## Every run on the plant's floor: is it drivable?")
    w("")
    w("The plant's own figures per run (docs/sim.md, \"Slip\": Coulomb friction at the driven wheels,")
    w("lift-off and tip-over). Drivable: no contact lifts, no tip-over, the friction the motion asks")
    w("of the driven wheels stays within what the plan's floor allows (coefficient less margin), and")
    w("the wheels slip at most 5 mm over the run (docs/experiments.md, \"Drivable\").")
    w("")
    w("| run | floor | friction used (right, left) | slip (right, left) | least normal force | lift-offs | drivable |")
    w("|---|---|---|---|---|---|---|")
    for r in runs:
        s = r["s"]
        w("| %s | %.2f | %.3f, %.3f | %.2f mm, %.2f mm | %.0f N | %d | %s |" % (
            r["name"], s["floor_friction"], s["peak_friction_used"][0], s["peak_friction_used"][1],
            1e3 * s["slip_distance_m"][0], 1e3 * s["slip_distance_m"][1], s["min_normal_force_n"],
            sum(s["lift_events"]), drivable(r)))
    w("")


def weak_section(w, runs, find):
    w("## Weak motors: the torque binds first (Figs. 7 and 9)")
    w("")
    r0 = find("w1", "off")
    if r0 is None:
        w("(not run)")
        w("")
        return
    s = r0["s"]
    w("config/weak.ini: drives of %.2f N m and a slow motor line, on the paper's 17 s run: nominal peak %.2f N m"
      % (s["tau_max_nm"], s["nominal_peak_nm"]))
    w("= %.2f x the limit; eta^2 by (4-7) = %.4f (the paper: 0.84), eta_paper = %.4f, T/eta_paper = %.2f s"
      % (s["nominal_peak_nm"] / s["tau_max_nm"], s["eta2_torque"], s["eta_paper"], s["scaled_duration_paper_s"]))
    w("(the paper: 18.58 s).")
    w("")
    w("| mode | run duration | peak commanded | step saturations (cycles) | drive clamps | max tracking error | final error (x_e, y_e, theta_e) | state |")
    w("|---|---|---|---|---|---|---|---|")
    for r in sorted([r for r in runs if r["scenario"] == "w1"], key=lambda r: MODE_ORDER.get(r["mode"], 9)):
        s = r["s"]
        w("| %s | %.2f s | %.2f N m | %d | %d | %.4f m | %s | %s%s |" % (
            r["mode"], s["run_duration_s"], s["peak_cmd_nm"], s["saturation_count"], s["plant_clamp_count"],
            s["max_tracking_error_m"], err_triplet(s["final_error_x_m"], s["final_error_y_m"], s["final_error_theta_deg"]),
            s["final_state"], "" if s["fault"] == "NONE" else " (" + s["fault"] + ")"))
    w("")
    a, b = find("w1", "off"), find("w1", "online")
    if a and b:
        a, b = a["s"], b["s"]
        w("With scaling off the step clips the torque in %d cycles and the robot ends %.4f m from the goal;"
          % (a["saturation_count"], a["final_position_error_m"]))
        w("the online scaler clips in %d cycles and ends %.4f m from it, taking %.2f s."
          % (b["saturation_count"], b["final_position_error_m"], b["run_duration_s"]))
        w("")


def slippery_section(w, find):
    w("## A slippery floor (0.3)")
    w("")
    rows = [(scn, m) for scn in ("f1", "f2") for m in ("paper", "time-optimal")]
    w("| plan | mode | run duration | friction used | slip (right, left) | peak slip speed | max tracking error | final error |")
    w("|---|---|---|---|---|---|---|---|")
    for scn, mode in rows:
        r = find(scn, mode)
        if r is None:
            continue
        s = r["s"]
        w("| %s | %s | %.2f s | %.3f | %.1f mm, %.1f mm | %.3f m/s | %.4f m | %.4f m |" % (
            "made for 0.8" if scn == "f1" else "made for 0.3", mode, s["run_duration_s"], max(s["peak_friction_used"]),
            1e3 * s["slip_distance_m"][0], 1e3 * s["slip_distance_m"][1], max(s["peak_slip_m_s"]),
            s["max_tracking_error_m"], s["final_position_error_m"]))
    w("")
    w("The plan made for the workshop floor asks more grip than 0.3 gives where it speeds up: the")
    w("wheels slip, the encoders count turns the robot did not make, and dead reckoning drifts. The")
    w("plan made for the slippery floor is slower and does not slip.")
    w("")


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--manifest", required=True, help="runs.json from tools/sil/run-experiments")
    ap.add_argument("--out", required=True, help="output directory for report.md and the PNGs")
    args = ap.parse_args(argv)
    with open(args.manifest) as f:
        manifest = json.load(f)
    base = os.path.dirname(os.path.abspath(args.manifest))
    os.makedirs(args.out, exist_ok=True)

    runs = []
    for r in manifest["runs"]:
        jpath = os.path.join(base, r["json"])
        with open(jpath) as f:
            summary = json.load(f)
        csv = os.path.join(base, r["csv"]) if r.get("csv") else None
        runs.append({"name": r["name"], "scenario": r["scenario"], "mode": r["mode"], "s": summary, "csv": csv,
                     "plan": r.get("plan")})

    def find(scn, mode):
        for r in runs:
            if r["scenario"] == scn and r["mode"] == mode:
                return r
        return None

    main_mode = manifest.get("main_mode", "online")
    lines = []
    w = lines.append
    w("# SIL experiments: Kim & Moon (2003), section 6")
    w("")
    w("Generated by `tools/report/sil_report.py` from the runs of `tools/sil/run-experiments`.")
    w("Controller: the firmware's step function (`wmr_step`); robot: the independent plant")
    w("simulator (`sim/`, docs/sim.md), in lock-step in one process (`wmr-sil`).")
    w("")
    w("Seed %s; sensor noise %s rad/s on the wheel speeds and %s counts of encoder jitter;"
      % (manifest.get("seed", "?"), fmt(runs[0]["s"]["velocity_noise_rad_s"], "g"),
         fmt(runs[0]["s"]["encoder_noise_counts"], "g")))
    w("modelling uncertainty %s %% (plant masses, inertias, friction off from the controller's"
      % fmt(runs[0]["s"]["uncertainty_percent"], "g"))
    w("configuration). Plans: %s." % manifest.get("planner", "?"))
    w("Errors are the TRUE plant pose minus the goal at the end of the run.")
    w("")
    w("## Our figures beside the paper's")
    w("")
    w("Scaler = eta^2 of (4-7) (NOTES.md: the paper's printed scaler is eta^2 and the run")
    w("time divides by eta). Our rows: the %s mode (the default: it keeps the nominal time law" % main_mode)
    w("while the limits leave room) and the paper's constant-eta mode (eta > 1 shortens the run,")
    w("within the speed and acceleration caps and what the floor and the contacts allow: the plan's")
    w("eta_paper, docs/planner.md).")
    w("")
    w("| | nominal peak torque | scaler eta^2 (4-7) | scaled duration T/eta | T/eta_paper (caps, grip, contacts) | run duration | final error (x_e, y_e, theta_e) |")
    w("|---|---|---|---|---|---|---|")
    for scn in ("s1", "s2"):
        p = PAPER[scn]
        w("| paper, %s | %.2f N m | %.2f | %s | - | %s | %s |" % (
            "scenario 1 (no load)" if scn == "s1" else "scenario 2 (20 kg)", p["peak_nm"], p["scaler"],
            fmt(p["duration_s"], ".2f") + " s" if p["duration_s"] else "%.2f s (from 0.73)" % (17 / math.sqrt(p["scaler"])),
            fmt(p["duration_s"], ".2f") + " s" if p["duration_s"] else "not given",
            "(%+.3f m, %+.3f m, %g deg)" % p["err"]))
        for mode in (main_mode, "paper"):
            r = find(scn, mode)
            if r is None:
                w("| ours, %s, %s scaling | (not run) | | | | | |" % (scn, mode))
                continue
            s = r["s"]
            w("| ours, %s, %s scaling | %.2f N m | %.3f | %.2f s | %.2f s | %.2f s | %s |" % (
                "scenario 1" if scn == "s1" else "scenario 2", mode, s["nominal_peak_nm"], s["eta2_torque"],
                s["nominal_duration_s"] / math.sqrt(s["eta2_torque"]), s["scaled_duration_paper_s"], s["run_duration_s"],
                err_triplet(s["final_error_x_m"], s["final_error_y_m"], s["final_error_theta_deg"])))
    w("")
    s1 = find("s1", main_mode)
    if s1 is not None:
        s = s1["s"]
        w("Why our peak differs from 35.84 N m: with Table 1's masses, gear ratio 4 and wheel radius")
        w("0.18 m, the 17 s run needs only %.2f N m at the motor (nominal peak of our model), eta^2 = %.3f."
          % (s["nominal_peak_nm"], s["eta2_torque"]))
        if s["eta2_torque"] >= 1.0:
            w("The limit does not bind: the paper's rule (4-7) would *shorten* the run (T/eta = %.2f s;"
              % (s["nominal_duration_s"] / math.sqrt(s["eta2_torque"])))
            w("%.2f s with the plan's eta_paper = %.4f, which the floor's grip binds before the caps:"
              % (s["scaled_duration_paper_s"], s["eta_paper"]))
            w("docs/model.md, \"Which limit binds\").")
        w("A physically consistent model of Table 1 cannot reach the paper's 35.84 N m on a 17 s run")
        w("(NOTES.md, last section), so the torque's scaling is shown on a robot whose motors are weak")
        w("enough that it binds first: the weak-motor robot below.")
        w("")

    drivable_section(w, runs)
    weak_section(w, runs, find)
    slippery_section(w, find)
    sdot_figs = time_optimal_section(w, runs, find, base, args.out)

    campaign_csv = os.path.join(base, "campaign", "campaign.csv")
    if os.path.exists(campaign_csv):
        w(campaign_report.campaign_section(campaign_csv, args.out).rstrip())
        w("")
        with open(os.path.join(base, "campaign.txt")) as f:
            w("```")
            w(f.read().rstrip())
            w("```")
        w("")
    bench = os.path.join(base, "bench_sil.txt")
    if os.path.exists(bench):
        w("## Speed of the in-process SIL (bench_sil, scenario 1)")
        w("")
        w("```")
        with open(bench) as f:
            w(f.read().rstrip())
        w("```")
        w("")
    # figures
    w("## Figures")
    w("")
    figs = []
    for scn in ("s1", "s2", "w1"):
        r = find(scn, main_mode)
        if r is None or not r["csv"]:
            continue
        d = load_csv(r["csv"])
        t = SCENARIO_TITLE[scn] + " (%s)" % main_mode
        s = r["s"]
        fv, ft = "fig_%s_velocity.png" % scn, "fig_%s_torque.png" % scn
        fig_velocity(d, t, os.path.join(args.out, fv))
        fig_torques(d, t, os.path.join(args.out, ft), s["tau_min_nm"], s["tau_max_nm"])
        path_runs = [(main_mode, d)]
        if scn == "w1":
            off = find("w1", "off")
            if off and off["csv"]:
                path_runs.append(("scaling off", load_csv(off["csv"])))
        fp = "fig_%s_path.png" % scn
        fig_path(path_runs, SCENARIO_TITLE[scn], os.path.join(args.out, fp))
        figs += [(t + ": velocity", fv), (t + ": torques", ft), (SCENARIO_TITLE[scn] + ": path", fp)]
    for scn in ("w1", "f1"):
        sr = [(r["mode"], load_csv(r["csv"])) for r in sorted(
            [r for r in runs if r["scenario"] == scn and r["csv"]], key=lambda r: MODE_ORDER.get(r["mode"], 9))]
        if sr:
            s = find(scn, sr[0][0])["s"]
            fc = "fig_%s_modes_torque.png" % scn
            fig_compare_torque(sr, SCENARIO_TITLE[scn], os.path.join(args.out, fc), s["tau_min_nm"], s["tau_max_nm"])
            fp = "fig_%s_modes_path.png" % scn
            fig_path(sr, SCENARIO_TITLE[scn] + " (every mode)", os.path.join(args.out, fp))
            figs += [(SCENARIO_TITLE[scn] + ": torque per mode", fc),
                     (SCENARIO_TITLE[scn] + ": path and tracking error per mode", fp)]
    figs = sdot_figs + figs
    for title, f in figs:
        w("### %s" % title)
        w("")
        w("![%s](%s)" % (title, f))
        w("")
    with open(os.path.join(args.out, "report.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("sil_report: wrote %s and %d figures" % (os.path.join(args.out, "report.md"), len(figs)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
