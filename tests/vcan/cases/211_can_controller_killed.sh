#!/usr/bin/env bash
# vcan-timeout-s: 600
# The real controller (wmr-controller --hal socketcan:vcan0 --free-run, paper
# plan) against wmr-sim-drives --lockstep is SIGKILLed mid-run, then (a second
# run) SIGSTOPped (a hung controller). Judged from the candump log alone
# (tests/hal/test_controller_loss_log.py, pytest, judging as
# tests/hal/can_controller_loss.py says): both drives, which the controller was
# driving, leave Operation enabled, send EMCY 0x8130 and stop applying its
# torque within the consumer heartbeat time (0x1016:01) + 2 SYNC periods of
# the controller's last frame, and not before the consumer time after its last
# heartbeat (docs/can.md, "Master heartbeat"); the plant comes to rest (both
# drives' velocity actual, mean of 20 TPDO2s, below encoder_counts_per_rev /
# 100 counts/s within 500 SYNCs + the fastest wheel's speed at the reaction /
# 200 counts/s per SYNC, can_controller_loss.py); the stopped controller,
# continued, does not drive them again. The consumer time is the
# guest's relaxed one (can_config: emulation stalls processes for hundreds of
# ms); a bus observer sends SYNC after the kill so that the drives' synchronous
# TPDOs show their state.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
[[ -x "$CTL" ]] || fail "$CTL is not built"
PROBE="$can_root/tests/hal/can_controller_loss.py"
JUDGE="$can_root/tests/hal/test_controller_loss_log.py"
consumer_ms=$(sed -n 's/^master_heartbeat_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG") $(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"
rest_counts_s=$(($(sed -n 's/^encoder_counts_per_rev *= *\([0-9]*\).*/\1/p' "$CONFIG") / 100))
note "consumer heartbeat time ${consumer_ms} ms (guest), nodes $nodes, at rest below $rest_counts_s counts/s"

# run SIGNAL: boot, drive the paper plan until 1500 SYNCs are on the bus, then
# the probe sends SIGNAL to the controller and SYNCs for consumer + 2.5 s. A
# stopped controller is then continued (SIGCONT): it must find the drives
# stopped and not drive them again (it latches a fault), then it is killed.
run() {
  local sig=$1 log="$WORK/candump-$1.log" t=0
  start_candump "$log"
  start_sim --lockstep --duration 500 --seed 1
  "$CTL" --plan builtin:paper --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run --no-log \
    >"$WORK/ctl-$sig.out" 2>&1 &
  local ctl=$!
  can_pids+=("$ctl")
  wait_syncs 1500 "$CANDUMP_TMP" "$ctl" "$WORK/ctl-$sig.out" "the SIG$sig"
  "$PY" "$PROBE" probe "$IFACE" "$ctl" "$sig" "$("$PY" -c "print($consumer_ms / 1000 + 2.5)")" $nodes
  local resumed=()
  if [[ $sig == STOP ]]; then
    kill -CONT "$ctl"
    resumed=(--resumed)
    t=0
    while kill -0 "$ctl" 2>/dev/null && ((t < 50)); do sleep 0.2; t=$((t + 1)); done
    grep -E "fault|FAULT" "$WORK/ctl-$sig.out" | head -n 3 || true # its word, for the reader only
  fi
  kill -KILL "$ctl" 2>/dev/null || true
  wait "$ctl" 2>/dev/null || true
  # SIGKILLed: the unclean-exit marker stays (docs/control.md, "Restart safety"); a stopped controller,
  # continued, may have ended on its fault (marker removed) before the kill. Acknowledged for the next run.
  if [[ $sig == KILL && ! -e "$STATE_DIRECTORY/controller.running" ]]; then
    fail "SIGKILL: no unclean-exit marker left in $STATE_DIRECTORY"
  fi
  if [[ $sig == KILL ]]; then refused_start; fi
  "$CTL" --ack-unclean-exit >/dev/null || fail "SIG$sig: --ack-unclean-exit failed"
  kill -TERM "$SIM_PID"; wait "$SIM_PID" 2>/dev/null || true
  stop_candump
  grep "heartbeat event" "$WORK/sim.err" || true # the simulator's word, for the reader only
  note "SIG$sig: judged from $(wc -l <"$log") frames of candump"
  # pytest (-s: each check's line; -rA: every test's outcome)
  "$PY" -m pytest -s -rA -p no:cacheprovider "$JUDGE" --candump-log "$log" --consumer-ms "$consumer_ms" \
      --nodes "${nodes/ /,}" "${resumed[@]}" --rest-below-counts-s "$rest_counts_s" ||
    fail "SIG$sig: the drives did not stop in time, the plant did not come to rest, or they were driven again"
}
# refused_start: after the SIGKILL, before the acknowledgement, a start must
# refuse to move (docs/control.md, "Restart safety"): exit 2, a message naming
# the marker and the acknowledge command, and not one frame of the controller
# on the bus (NMT, SYNC, its heartbeat 0x77F, an RPDO or an SDO request).
refused_start() {
  local before after rc=0 out="$WORK/ctl-refused.out"
  sleep 0.3
  before=$(wc -l <"$CANDUMP_TMP")
  "$CTL" --plan builtin:paper --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run --no-log \
    >"$out" 2>&1 || rc=$?
  sleep 0.5
  after=$(wc -l <"$CANDUMP_TMP")
  ((rc == 2)) || { cat "$out"; fail "start after SIGKILL: exit $rc, want 2 (refused)"; }
  grep -q "$STATE_DIRECTORY/controller.running" "$out" || { cat "$out"; fail "start after SIGKILL: the message does not name the marker"; }
  grep -q -- "--ack-unclean-exit" "$out" || { cat "$out"; fail "start after SIGKILL: the message does not name the acknowledge command"; }
  local sent
  sent=$(sed -n "$((before + 1)),${after}p" "$CANDUMP_TMP" | grep -cE ' (000|080|77F|20[0-9A-F]|60[0-9A-F])#' || true)
  ((sent == 0)) || fail "start after SIGKILL: $sent frames of the controller on the bus while it refused"
  note "start after SIGKILL refused (exit 2, $((after - before)) frames on the bus meanwhile, none of the controller): $(head -c 200 "$out")"
}
run KILL
run STOP
echo PASS
