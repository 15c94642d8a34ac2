#!/usr/bin/env bash
# vcan-timeout-s: 300
# The project's master (wmr-can-master) against two drives built on a
# third-party CANopen library: python canopen 2.4.1 LocalNodes with the CiA
# 301/402 objects of the boot script and a small CiA 402 state machine on top
# (tests/hal/canopen_localnode_drives.py, whose docstring says what this can
# and cannot show: LocalNode has no heartbeat consumer, so the drives'
# reaction to a dead master is not shown here, only that 0x1016:01 and 0x6007
# are stored and read back). The LocalNodes' heartbeat reports 0x00 from the
# write of 0x1017 until NMT start. Two runs, each must pass:
#   localnode  the LocalNode as it is: its first heartbeat (0x00) is on the
#              bus before its SDO response to the write of 0x1017
#   hb-after   the same drives with the heartbeat started after that response
# Judged from each run's candump log: the boot script's SDO writes
# acknowledged in order without abort, boot-up after NMT reset communication,
# both drives in Operation enabled (0x1237: bit 12 in CST), the torque
# commanded by RPDO1 and integrated by the drives, the stop (quick stop, then
# disable voltage, then NMT pre-operational); the log decodes with the DBC.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
rated_mnm=12000 # the LocalNode drives' 0x6076: the master scales its torque by what it reads
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG"),$(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"
mode_name=$(sed -n 's/^mode *= *\([a-z]*\).*/\1/p' "$CONFIG")
[[ $mode_name == cst ]] || fail "the case expects [drive] mode = cst, $CONFIG has '$mode_name'"
torque_nm=1.0
torque_pm=$("$PY" -c "print(round($torque_nm / ($rated_mnm / 1000) * 1000))")
failed=()

# run NAME [DRIVE-OPTIONS]: one boot, 300 cycles, stop, judged; a failure is recorded, not fatal
run() {
  local name=$1 log="$WORK/candump-$1.log" t0 drives why=""; shift
  note "run $name: LocalNode drives $* ($nodes), wmr-can-master --free-run --cycles 300 --torque $torque_nm,$torque_nm"
  start_candump "$log"
  "$PY" "$can_root/tests/hal/canopen_localnode_drives.py" run --iface "$IFACE" --nodes "$nodes" \
    --rated-torque-mnm "$rated_mnm" --duration 200 "$@" >"$WORK/drives-$name.out" 2>&1 &
  drives=$!
  can_pids+=("$drives")
  for _ in $(seq 1 300); do grep -q ': up$' "$WORK/drives-$name.out" && break; sleep 0.1; done
  grep -q ': up$' "$WORK/drives-$name.out" || { cat "$WORK/drives-$name.out"; fail "the LocalNode drives did not come up in 30 s"; }
  t0=$(date +%s.%N)
  run_master 120 --free-run --cycles 300 --torque "$torque_nm,$torque_nm"
  note "run $name: wmr-can-master exit status $MASTER_RC after $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b-a}') s (guest)"
  sleep 0.3
  kill -TERM "$drives" 2>/dev/null || true
  wait "$drives" 2>/dev/null || true
  cat "$WORK/drives-$name.out"
  stop_candump
  # the log for the reader, next to the suite's case logs (the build tree is the host's)
  local keep="$WMR_BUILD_DIR/Testing/vcan/215_canopen_localnode_drives.$name.candump.log"
  if mkdir -p "$(dirname "$keep")" 2>/dev/null && cp "$log" "$keep" 2>/dev/null; then note "candump log kept in $keep"; fi
  if ((MASTER_RC != 0)); then
    why="wmr-can-master exit status $MASTER_RC (0 expected)"
    note "run $name: the boot's frames of node 1 (NMT, SDO, heartbeat) up to the failure:"
    grep -E ' (000|581|601|701)#' "$log" | head -n 60 || true
  else
    local s
    s="$(master_summary)"
    [[ "$(json_field "$s" statusword.0)" == 0x1237 && "$(json_field "$s" statusword.1)" == 0x1237 ]] \
      || why="the master's summary: statuswords not Operation enabled (CST): $s"
    (($(json_field "$s" unknown_frames) == 0)) || note "run $name: the master counted $(json_field "$s" unknown_frames) unknown frames (late SDO replies it gave up)"
  fi
  note "run $name: judged from $(wc -l <"$log") frames of candump"
  # tests/hal/test_canopen_localnode_drives.py (pytest, -s: each test's PASS/FAIL line) says what is judged
  "$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_canopen_localnode_drives.py" \
    --localnode-log "$log" --nodes "$nodes" --torque-permille "$torque_pm,$torque_pm" --mode 10 \
    || why="${why:+$why; }the candump log does not show boot, enable, drive and stop"
  "$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_candump_dbc.py" -k "not test_decoder_rejects" --dbc "$DBC" \
    --candump-log "$log" || why="${why:+$why; }the candump log does not decode with $DBC"
  if [[ -n $why ]]; then echo "FAIL run $name: $why"; failed+=("$name"); else echo "PASS run $name"; fi
}
run localnode
run hb-after --hb-after-reply
((${#failed[@]} == 0)) || fail "runs failed: ${failed[*]}"
echo PASS
