#!/usr/bin/env bash
# vcan-timeout-s: 300
# Real-time mode: wmr-sim-drives --realtime advances the plant on the wall
# clock; the master paces itself with clock_nanosleep at [loop] rate_hz. At
# 100 Hz (the emulated guest cannot keep 1 kHz) over 3 s: the plant's time
# follows the wall clock (within 10 %), the drives are enabled and driven, no
# fault. The TPDO timeout is 10 cycles here: the guest's scheduling stalls
# are not what this case tests.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
can_config 50 2000 100 10
grep -q '^rate_hz = 100$' "$CONFIG" || fail "rate_hz not set in $CONFIG"
start_sim --realtime --exit-on-stop --duration 60
run_master 60 --cycles 300 --torque 1.0,1.0 --deadline-ms 8
((MASTER_RC == 0)) || fail "master exit status $MASTER_RC"
wait_pid "$SIM_PID" 20
j="$(sim_summary)"; echo "$j"
[[ "$(json_field "$j" mode)" == realtime ]] || fail "not in real-time mode: $j"
"$PY" -c 'import json,sys; d=json.loads(sys.argv[1]); r=d["plant_time_s"]/d["wall_s"]; print("plant time / wall time = %.3f" % r); sys.exit(0 if abs(r-1)<0.1 else 1)' "$j" \
  || fail "plant time does not follow the wall clock"
(($(json_field "$j" syncs) >= 300)) || fail "too few SYNCs: $j"
"$PY" -c 'import json,sys; d=json.loads(sys.argv[1]); sys.exit(0 if d["y_m"] > 0.01 else 1)' "$j" || fail "the robot did not move: $j"
echo PASS
