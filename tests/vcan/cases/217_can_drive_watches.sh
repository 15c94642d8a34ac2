#!/usr/bin/env bash
# vcan-timeout-s: 500
# The drives' own watches on the controller besides its heartbeat: the RPDO
# deadline (0x1400:05 = rpdo_timeout_ms, written and read back at boot) and
# the SYNC watch (0x1006, CiA 301: 1.5 periods; here wmr-sim-drives
# --sync-loss-ms). The controller (wmr-controller --free-run, paper plan) is
# on vcan0, the simulated drives (--lockstep) on vcan1, joined by can-gw both
# ways as in 212. After 1500 SYNCs on the drives' side the rule towards the
# drives is replaced by one that passes everything but
#   rpdo: the RPDO1s (ids 0x200..0x203: `-f 200~7FC`), then, in a second run,
#   sync: the SYNC (id 0x080: `-f 080~7FF`),
# while the controller's heartbeat goes on. Judged from the drives' side
# candump alone (tests/hal/test_drive_watches_log.py, pytest; its judges in
# tests/hal/can_drive_watches.py): each drive sends EMCY 0x8250
# (RPDO timeout) / 0x8100 (SYNC loss) not before its window after the last
# frame it got and within the bound printed beside the measured delay; after
# the RPDO timeout its statusword leaves Operation enabled. Guest
# relaxations (vcan_lib.sh): RPDO deadline 2500 ms (45 ms on the robot), SYNC
# watch 1000 ms here (1.5 ms on the robot), the controller's TPDO timeout 100
# cycles; the 2000 ms heartbeat consumer is kept from firing by the
# controller's heartbeat, which passes.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
# the controller's TPDO timeout 100 cycles (3 on the robot): a guest stall
# must not end the run before the cut; the cut itself is on the drives' side
can_config 50 2000 1000 100
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
[[ -x "$CTL" ]] || fail "$CTL is not built"
JUDGE="$can_root/tests/hal/test_drive_watches_log.py"
drive_bus
rpdo_ms=$(sed -n 's/^rpdo_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")
sync_ms=1000
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG") $(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"
note "controller on $IFACE, drives on $SIM_IFACE; RPDO deadline ${rpdo_ms} ms, SYNC watch ${sync_ms} ms (guest), nodes $nodes"

# run_cut KIND FILTER EMCY_HEX: one run, the frames FILTER lets through after
# 1500 SYNCs; waits (at most 30 s) for both drives' EMCY with code bytes
# EMCY_HEX, then ends the run and judges its candump log.
run_cut() {
  local kind=$1 filter=$2 emcy=$3 window t=0
  window=$([[ "$kind" == rpdo ]] && echo "$rpdo_ms" || echo "$sync_ms")
  join_buses
  local log="$WORK/candump-$kind.log"
  start_candump "$log" "$SIM_IFACE"
  SIM_IFACE="$SIM_IFACE" CAN_SYNC_LOSS_MS=$sync_ms start_sim --lockstep --duration 300 --seed 1
  "$CTL" --plan builtin:paper --config "$CONFIG" --mode online --hal "socketcan:$IFACE" --free-run --no-log \
    >"$WORK/ctl-$kind.out" 2>&1 &
  local ctl=$!
  can_pids+=("$ctl")
  wait_syncs 1500 "$CANDUMP_TMP" "$ctl" "$WORK/ctl-$kind.out" "the $kind cut (SYNCs on $SIM_IFACE)"
  kill -0 "$ctl" 2>/dev/null || { cat "$WORK/ctl-$kind.out"; fail "the controller ended before the $kind cut"; }
  grep -q FAULT "$WORK/ctl-$kind.out" && { cat "$WORK/ctl-$kind.out"; fail "the controller faulted before the $kind cut"; }
  cangw -D -s "$IFACE" -d "$SIM_IFACE" -e || fail "cangw -D $IFACE -> $SIM_IFACE failed"
  cangw -A -s "$IFACE" -d "$SIM_IFACE" -e -f "$filter" || fail "cangw -A ... -f $filter failed"
  note "$kind: cut at $(date +%s.%N) (can-gw $IFACE -> $SIM_IFACE now -f $filter)"
  while (($(grep -cE " 08[0-9A-F]#${emcy}" "$CANDUMP_TMP" || true) < 2)) && ((t < 150)); do sleep 0.2; t=$((t + 1)); done
  sleep 1 # the statuswords after the reaction
  kill -TERM "$ctl" 2>/dev/null || true
  wait_pid "$ctl" 30
  "$CTL" --ack-unclean-exit >/dev/null 2>&1 || true
  kill -TERM "$SIM_PID" 2>/dev/null || true
  wait "$SIM_PID" 2>/dev/null || true
  stop_candump
  cangw -F
  grep -E "event" "$WORK/sim.err" || true # the simulator's word, for the reader only
  note "$kind: judged from $(wc -l <"$log") frames of candump on $SIM_IFACE"
  # pytest (-s: each drive's line; -rA: every test's outcome)
  "$PY" -m pytest -s -rA -p no:cacheprovider "$JUDGE" --candump-log "$log" --watch "$kind" --window-ms "$window" \
    --nodes "${nodes/ /,}" || fail "$kind cut: the drives did not react as their watch says"
}

run_cut rpdo 200~7FC 5082
run_cut sync 080~7FF 0081
echo PASS
