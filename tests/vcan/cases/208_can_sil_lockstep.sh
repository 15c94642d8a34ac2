#!/usr/bin/env bash
# vcan-timeout-s: 1200
# SIL over vcan in lock-step: scenario 1 (Table 1 robot,
# no load, (0,0,0) -> (1.5 m, 7 m, 90 deg), 17 s nominal, online scaling, seed
# 1, default noise, 5 % uncertainty) run by wmr-controller --hal
# socketcan:vcan0 --free-run against wmr-sim-drives --lockstep ends with the
# same final error as the in-process wmr-sil, within 1 mm; the candump log of
# the run decodes with tools/wmr.dbc (every frame known).
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
PLAN_TOOL="$WMR_BUILD_DIR/tools/planner/wmr-plan"
SIL="$WMR_BUILD_DIR/tools/sil/wmr-sil"
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
for x in "$PLAN_TOOL" "$SIL" "$CTL"; do [[ -x "$x" ]] || fail "$x is not built"; done
default_ini="$can_root/config/default.ini"
"$PLAN_TOOL" --config "$default_ini" --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 17 --out "$WORK/s1.bin" >"$WORK/plan.out" \
  || { cat "$WORK/plan.out"; fail "wmr-plan failed"; }
"$SIL" --config "$default_ini" --plan "$WORK/s1.bin" --mode online --seed 1 --noise default --uncertainty 5 \
  --json "$WORK/sil.json" >"$WORK/sil.out" 2>&1 || { cat "$WORK/sil.out"; fail "wmr-sil failed"; }
tail -n 5 "$WORK/sil.out"
# the same robot; only the heartbeat consumer is relaxed for the emulated guest
start_candump "$WORK/candump.log"
start_sim --lockstep --exit-on-stop --duration 1100 --seed 1 --noise default --uncertainty 5 --substeps 2 \
  --start-pose 0,0,0 --summary "$WORK/simsum.json"
set +e
timeout 1100 "$CTL" --plan "$WORK/s1.bin" --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run \
  --no-log --summary-json "$WORK/ctl.json" >"$WORK/ctl.out" 2>&1
ctl_rc=$?
set -e
grep -v -E "^  (<|>=) " "$WORK/ctl.out" | tail -n 25
((ctl_rc == 0)) || fail "wmr-controller exit status $ctl_rc"
wait_pid "$SIM_PID" 30
stop_candump
j="$(cat "$WORK/simsum.json")"; echo "$j"
"$PY" - "$WORK/sil.json" "$WORK/simsum.json" <<'PYEOF' || fail "final errors differ"
import json, math, sys
sil = json.load(open(sys.argv[1]))
sim = json.loads(open(sys.argv[2]).read())
goal = sil["goal"]
ex, ey = sim["x_m"] - goal[0], sim["y_m"] - goal[1]
eth = math.degrees(sim["theta_rad"] - goal[2])
print("in-process SIL final error: (%.3f, %.3f) mm, %.4f deg" % (1e3 * sil["final_error_x_m"], 1e3 * sil["final_error_y_m"], sil["final_error_theta_deg"]))
print("vcan SIL final error:       (%.3f, %.3f) mm, %.4f deg" % (1e3 * ex, 1e3 * ey, eth))
d = math.hypot(ex - sil["final_error_x_m"], ey - sil["final_error_y_m"])
print("difference: %.3f mm (bound 1 mm)" % (1e3 * d))
sys.exit(0 if d <= 1e-3 else 1)
PYEOF
"$PY" "$can_root/tests/hal/decode_candump_log.py" "$DBC" "$WORK/candump.log" >"$WORK/decode.txt" \
  || { cat "$WORK/decode.txt"; fail "frames the DBC does not know"; }
tail -n 1 "$WORK/decode.txt"
echo PASS
