#!/usr/bin/env bash
# vcan-timeout-s: 900
# The main job's system run (tools/system-run, docs/main-job.md) on scenario 2
# (the 20 kg load, config/load20.ini, the real plan of wmr-plan: 208 and 301
# run scenario 1 or builtin:paper without load): wmr-sim-drives --lockstep as
# the drives, wmr-controller over socketcan:vcan0 in its default scaling mode,
# the real lcm-logger, candump; then its report from the logs. Passes when the
# run is DONE, the plant's true final position equals the in-process wmr-sil's
# of the same plan, seed, noise and uncertainty within 1 mm (issue 5), no
# LCM message is undecodable, every CAN frame decodes with tools/wmr.dbc and
# their count equals the simulator's tx + rx counters (nothing lost), the
# controller missed no receive deadline, and no command left the limits.
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need candump /usr/bin/lcm-logger ip "$WMR_PYTHON"
B="$WMR_BUILD_DIR" T="$WMR_CASE_TMPDIR" S="$WMR_SOURCE_DIR"
for f in "$B/tools/planner/wmr-plan" "$B/tools/sil/wmr-sil" "$B/sim/cia402/wmr-sim-drives" \
  "$B/firmware/src/app/wmr-controller" "$B/lcmtypes/python/wmr/__init__.py"; do
  [[ -e "$f" ]] || vcan_fail "$f is not built (cmake --build $B)"
done
seed=7
mkdir -p "$T/plans" "$T/sil/runs"
"$B/tools/planner/wmr-plan" --config "$S/config/load20.ini" --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 \
  --duration 17 --out "$T/plans/s2.bin" >"$T/plan.out" 2>&1 || { cat "$T/plan.out"; vcan_fail "wmr-plan failed"; }
"$B/tools/sil/wmr-sil" --config "$S/config/load20.ini" --plan "$T/plans/s2.bin" --mode online --seed "$seed" \
  --noise default --uncertainty 5 --json "$T/sil/runs/s2_online.json" >"$T/sil.out" 2>&1 \
  || { cat "$T/sil.out"; vcan_fail "wmr-sil failed"; }
tail -n 3 "$T/sil.out"
"$S/tools/system-run" run --out "$T/system" --plans "$T/plans" --build "$B" --seed "$seed" --scenarios s2 \
  || vcan_fail "tools/system-run run failed"
"$S/tools/system-run" report --out "$T/system" --sil "$T/sil" --build "$B" --scenarios s2 >"$T/report.out" \
  || { cat "$T/report.out"; vcan_fail "tools/system-run report failed"; }
"$WMR_PYTHON" - "$T/system/system-report.json" <<'PY' || vcan_fail "the system run does not match (see above)"
import json, sys
r = json.load(open(sys.argv[1]))["scenarios"][0]
print(json.dumps(r, indent=1, sort_keys=True))
checks = [
    ("run state DONE", r["run_state"] == "DONE"),
    ("true final position within 1 mm of the in-process SIL's (%.4f mm)" % (1e3 * r["vcan_vs_sil_true_m"]),
     r["vcan_vs_sil_true_m"] <= 1e-3),
    ("no undecodable LCM message (%d)" % r["lcm_undecodable"], r["lcm_undecodable"] == 0),
    ("LCM messages logged (%d of %d)" % (r["lcm_logged"], r["lcm_published"]), r["lcm_logged"] > 0),
    ("every CAN frame decodes (%d of %d, %d unknown)" % (r["can_decoded"], r["can_frames"], r["can_unknown"]),
     r["can_unknown"] == 0 and r["can_decoded"] == r["can_frames"] > 0),
    ("bus log frames == simulator tx + rx (%d, %d)" % (r["can_frames"], r["sim_frames"]),
     r["can_frames"] == r["sim_frames"]),
    ("no receive-deadline miss (%d)" % r["rx_deadline_misses"], r["rx_deadline_misses"] == 0),
    ("peak command inside the limits (%.3f N m, limits %g..%g)" % (r["peak_command_nm"], r["tau_min_nm"], r["tau_max_nm"]),
     -r["peak_command_nm"] >= r["tau_min_nm"] and r["peak_command_nm"] <= r["tau_max_nm"]),
]
bad = [name for name, ok in checks if not ok]
for name, ok in checks:
    print(("ok   " if ok else "FAIL ") + name)
sys.exit(1 if bad else 0)
PY
echo PASS
