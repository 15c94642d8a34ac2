#!/usr/bin/python3
"""Plan the paper's scenario with wmr-plan, run wmr-controller on it in every
scaling mode against the ideal plant (free-run), and check the summaries:
final position error (simulated truth) < 1 mm, no saturation in the guarded
modes, and time-optimal at least 15 % shorter than the paper-eta run."""
import argparse
import json
import os
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--plan-tool", required=True)
    ap.add_argument("--controller", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--work", required=True)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    plan = os.path.join(a.work, "paper.plan")
    subprocess.run([a.plan_tool, "--config", a.config, "--out", plan, "--quiet"], check=True)
    runs = {}
    failures = []
    for mode in ["off", "paper", "paper-exact", "online", "time-optimal"]:
        js = os.path.join(a.work, f"summary-{mode}.json")
        p = subprocess.run([a.controller, "--config", a.config, "--plan", plan, "--mode", mode,
                            "--hal", "ideal", "--free-run", "--no-log", "--summary-json", js],
                           capture_output=True, text=True)
        if p.returncode != 0:
            failures.append(f"{mode}: exit {p.returncode}: {p.stderr.strip()}")
            continue
        with open(js) as f:
            s = json.load(f)
        runs[mode] = s
        err_mm = 1e3 * s["final_position_error_true_m"]
        print(f"{mode:13s} duration {s['run_duration_s']:.3f} s, final error {err_mm:.4f} mm, "
              f"saturated cycles {s['saturated_cycles']}, max |tau| {s['max_abs_torque_nm']:.2f} N m")
        if not err_mm < 1.0:
            failures.append(f"{mode}: final error {err_mm} mm >= 1 mm")
        if mode in ("online", "time-optimal") and s["saturated_cycles"] != 0:
            failures.append(f"{mode}: {s['saturated_cycles']} saturated cycles")
    if "paper" in runs and "time-optimal" in runs:
        ratio = runs["time-optimal"]["run_duration_s"] / runs["paper"]["run_duration_s"]
        print(f"time-optimal / paper-eta duration = {ratio:.3f}")
        if not ratio <= 0.85:
            failures.append(f"time-optimal run only {100 * (1 - ratio):.1f} % shorter than paper-eta")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
