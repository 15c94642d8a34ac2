#!/usr/bin/env bash
# vcan-timeout-s: 300
# The HAL's CiA 402 master brings the simulated drives (lock-step) to
# Operation enabled over vcan, drives them 500 cycles and stops them.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --exit-on-stop --duration 60
run_master 60 --free-run --cycles 500 --torque 1.0,1.0
((MASTER_RC == 0)) || fail "master exit status $MASTER_RC (0 expected)"
grep -q '^started boot_ms=' "$WORK/master.out" || fail "no 'started' line"
s="$(master_summary)"
[[ "$(json_field "$s" statusword.0)" == 0x1237 && "$(json_field "$s" statusword.1)" == 0x1237 ]] \
  || fail "statuswords not Operation enabled (CST): $s"
(($(json_field "$s" unknown_frames) == 0)) || fail "unknown frames: $s"
(($(json_field "$s" position_counts.0) > 0)) || fail "right wheel did not move forward: $s"
# SO_TIMESTAMPNS: the newest TPDO's kernel receive time (CLOCK_REALTIME) is
# recent: before the summary was printed and within 10 s of it
"$PY" -c 'import json,sys; d=json.loads(sys.argv[1]); a=d["rx_time_ns"]; b=d["realtime_ns"]; print("rx stamp %.3f s before the summary" % ((b-a)*1e-9)); sys.exit(0 if 0 < a <= b and b - a < 10e9 else 1)' "$s" \
  || fail "no kernel receive timestamp: $s"
wait_pid "$SIM_PID" 20
j="$(sim_summary)"
echo "$j"
[[ "$(json_field "$j" power.0)" == "Switch on disabled" && "$(json_field "$j" power.1)" == "Switch on disabled" ]] \
  || fail "drives not disabled after stop: $j"
[[ "$(json_field "$j" sdo_aborts.0)" == 0 && "$(json_field "$j" sdo_aborts.1)" == 0 ]] || fail "SDO aborts: $j"
(($(json_field "$j" syncs) >= 500)) || fail "too few SYNCs: $j"
echo PASS
