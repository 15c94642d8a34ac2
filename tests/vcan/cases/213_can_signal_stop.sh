#!/usr/bin/env bash
# vcan-timeout-s: 400
# SIGHUP, SIGQUIT, SIGTERM, SIGINT, each in its own run of the real controller
# (wmr-controller --hal socketcan:vcan0 --free-run, paper plan, LCM log to a
# file) against wmr-sim-drives --lockstep, sent mid-run (after 300 SYNCs) by
# tests/hal/can_signal_stop.py, which puts the marker frame 0x6F0#<signal>00
# on the bus just before kill() and 0x6F0#<signal>01 once it returned (an id
# no node uses), so that the log shows when. Judged from the candump log
# (tests/hal/test_signal_stop_log.py, pytest; its judges in can_signal_stop.py): both
# drives were driven; after the second marker at most one
# RPDO1 per drive with a nonzero torque (the cycle in flight), then quick stop
# (controlword 0x02) with torque 0, never a torque or 0x0F again, then disable
# voltage (0x00); the drives report it. Also: exit status 3 (docs/control.md,
# "Signals and exit status"; --help) and the controller's own LCM log ends
# with the stop cycle (fault QUICK_STOP, quick stop, zero torque command).
# The summary's stop_signal and stop_log_cycle are printed for the reader.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
[[ -x "$CTL" ]] || fail "$CTL is not built"
TYPES="$WMR_BUILD_DIR/lcmtypes/python"
[[ -f "$TYPES/wmr/__init__.py" ]] || fail "$TYPES: the generated Python LCM types are not built"
PROBE="$can_root/tests/hal/can_signal_stop.py"
JUDGE="$can_root/tests/hal/test_signal_stop_log.py"
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG") $(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"

run() {
  local sig=$1 log="$WORK/candump-$1.log" lcmlog="$WORK/ctl-$1.lcm" t=0 t0=$SECONDS
  start_candump "$log"
  start_sim --lockstep --duration 500 --seed 1
  "$CTL" --plan builtin:paper --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run \
    --lcm "file://$lcmlog?mode=w" --summary-json "$WORK/ctl-$sig.json" >"$WORK/ctl-$sig.out" 2>&1 &
  local ctl=$!
  can_pids+=("$ctl")
  wait_syncs 300 "$CANDUMP_TMP" "$ctl" "$WORK/ctl-$sig.out" "the SIG$sig"
  "$PY" "$PROBE" signal "$IFACE" "$ctl" "$sig"
  t=0
  while kill -0 "$ctl" 2>/dev/null; do
    sleep 0.1; t=$((t + 1))
    ((t < 300)) || fail "SIG$sig: controller still running 30 s after the signal"
  done
  local rc=0
  wait "$ctl" || rc=$?
  kill -TERM "$SIM_PID"; wait "$SIM_PID" 2>/dev/null || true
  stop_candump
  grep -E "stopped by|fault" "$WORK/ctl-$sig.out" | head -n 2 || true # its word, for the reader only
  ((rc == 3)) || { cat "$WORK/ctl-$sig.out"; fail "SIG$sig: exit status $rc, documented 3"; }
  note "SIG$sig: exit status 3 ok; $(wc -l <"$log") frames of candump (run $((SECONDS - t0)) s)"
  runs+=("$log,$sig,$lcmlog,$WORK/ctl-$sig.json")
}
runs=()
for sig in HUP QUIT TERM INT; do run "$sig"; done
# judged from the candump logs and the LCM logs, one pytest for the four runs (an interpreter start costs
# ~2 s in the guest; -s: each check's line; -rA: every test's outcome)
signal_runs=()
for r in "${runs[@]}"; do signal_runs+=(--signal-run "$r"); done
"$PY" -m pytest -s -rA -p no:cacheprovider "$JUDGE" --types-dir "$TYPES" --nodes "${nodes/ /,}" "${signal_runs[@]}" ||
  fail "the drives were not stopped in the next cycle, or a controller's LCM log does not end with the stop cycle"
echo PASS
