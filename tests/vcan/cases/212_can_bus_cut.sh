#!/usr/bin/env bash
# vcan-timeout-s: 400
# The bus is cut mid-run. The real controller (wmr-controller --hal
# socketcan:vcan0 --free-run, paper plan) is on vcan0, the simulated drives
# (wmr-sim-drives --lockstep) on vcan1; the kernel's CAN gateway (can-gw,
# `cangw -A -s A -d B -e`, both ways, with local echo as vcan needs) joins
# them. After 1500 SYNCs on the drives' side the probe deletes both rules
# (the cable is cut) and, as a bus observer on vcan1, sends SYNC and SDO
# uploads of torque actual. Judged from the drives' side candump alone
# (tests/hal/test_controller_loss_log.py, pytest, as 211): both drives leave Operation
# enabled, send EMCY 0x8130 and stop applying the controller's torque within
# the consumer heartbeat time + 2 SYNC periods of the controller's last frame
# that reached vcan1, not before the consumer time after its last heartbeat
# there, and the plant comes to rest (velocity actual below
# encoder_counts_per_rev / 100 counts/s within 500 SYNCs + the fastest wheel's
# speed / 200 counts/s per SYNC of the reaction, as 211).
# The controller, on its side, loses the drives' TPDOs and heartbeats: its
# fault and its vcan0 frames are printed for the reader only. The consumer
# time is the guest's relaxed one (can_config).
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
[[ -x "$CTL" ]] || fail "$CTL is not built"
PROBE="$can_root/tests/hal/can_controller_loss.py"
JUDGE="$can_root/tests/hal/test_controller_loss_log.py"
drive_bus
consumer_ms=$(sed -n 's/^master_heartbeat_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG") $(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"
rest_counts_s=$(($(sed -n 's/^encoder_counts_per_rev *= *\([0-9]*\).*/\1/p' "$CONFIG") / 100))
note "controller on $IFACE, drives on $SIM_IFACE; consumer heartbeat time ${consumer_ms} ms (guest), nodes $nodes"

join_buses
cangw -L || true # (cangw -L exits non-zero after listing)

log="$WORK/candump-drives.log"
start_candump "$log" "$SIM_IFACE"
drives_dump="$CANDUMP_TMP"
# the controller's side, for the reader only (to tmpfs, as start_candump: 9p is too slow for candump)
ctl_dump_tmp="$WORK/candump-ctl.tmp"
if [[ -d /dev/shm && -w /dev/shm ]]; then ctl_dump_tmp="$(mktemp /dev/shm/wmr-candump-ctl.XXXXXX)"; fi
candump -L -d -r 8388608 "$IFACE" >"$ctl_dump_tmp" 2>"$WORK/candump-ctl.err" &
ctl_dump=$!
can_pids+=("$ctl_dump")
SIM_IFACE="$SIM_IFACE" start_sim --lockstep --duration 500 --seed 1
"$CTL" --plan builtin:paper --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run --no-log \
  >"$WORK/ctl.out" 2>&1 &
ctl=$!
can_pids+=("$ctl")
wait_syncs 1500 "$drives_dump" "$ctl" "$WORK/ctl.out" "the cut (SYNCs on $SIM_IFACE)"
"$PY" "$PROBE" probe "$SIM_IFACE" "$ctl" "CUT:$IFACE" "$("$PY" -c "print($consumer_ms / 1000 + 2.5)")" $nodes
[[ -z "$(cangw -L 2>/dev/null | grep -- "-s" || true)" ]] || { cangw -L || true; fail "can-gw rules left after the cut"; }
# the controller's word, for the reader only: it lost the drives' TPDOs and heartbeats
t=0
while kill -0 "$ctl" 2>/dev/null && ((t < 150)); do sleep 0.2; t=$((t + 1)); done
kill -0 "$ctl" 2>/dev/null && { note "controller still running 30 s after the cut: killed"; kill -KILL "$ctl"; }
ctl_rc=0
wait "$ctl" 2>/dev/null || ctl_rc=$?
note "controller exit status $ctl_rc; its words:"
grep -E "FAULT|fault|WARNING|error" "$WORK/ctl.out" | head -n 4 | sed 's/^/   | /' || true
"$CTL" --ack-unclean-exit >/dev/null 2>&1 || true
kill -TERM "$SIM_PID"; wait "$SIM_PID" 2>/dev/null || true
kill -TERM "$ctl_dump"; wait "$ctl_dump" 2>/dev/null || true
mv "$ctl_dump_tmp" "$WORK/candump-ctl.log"
grep DROPCOUNT "$WORK/candump-ctl.err" || true # (reader only)
stop_candump
grep "heartbeat event" "$WORK/sim.err" || true # the simulator's word, for the reader only
note "controller side ($IFACE, reader only): $(grep -c ' 080#$' "$WORK/candump-ctl.log" || true) SYNCs, $(grep -cE ' 20[12]#02000000$' "$WORK/candump-ctl.log" || true) quick-stop RPDO1s (controlword 0x02, torque 0), $(grep -c ' 000#80' "$WORK/candump-ctl.log" || true) NMT pre-operational; last RPDO1s: $(grep -E ' 20[12]#' "$WORK/candump-ctl.log" | tail -n 4 | awk '{print $3}' | tr '\n' ' ')"
note "judged from $(wc -l <"$log") frames of candump on $SIM_IFACE"
# pytest (-s: each check's line; -rA: every test's outcome)
"$PY" -m pytest -s -rA -p no:cacheprovider "$JUDGE" --candump-log "$log" --consumer-ms "$consumer_ms" \
    --nodes "${nodes/ /,}" --rest-below-counts-s "$rest_counts_s" ||
  fail "bus cut: the drives did not stop in time or the plant did not come to rest"
echo PASS
