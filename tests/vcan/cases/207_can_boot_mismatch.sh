#!/usr/bin/env bash
# vcan-timeout-s: 300
# A drive whose 0x6076 motor rated torque cannot scale the loop's torques (0.9 N m:
# the loop's 30 N m would be 33333 per mille, beyond the int16 target) fails the
# boot, with a message naming node, object and value; the master exits (status 1)
# instead of enabling it (docs/can.md, "Drive description").
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --duration 20 --rated-torque-mnm 0:900
run_master 30 --free-run --cycles 100
((MASTER_RC == 1)) || fail "master exit status $MASTER_RC (1: start failed expected)"
grep -qF 'text="node 1: 0x6076 motor rated torque is 900 mN m: the loop'"'"'s largest torque 30 N m would be 33333 per mille of it, must be 100..32767 (int16 target 0x6071, 1 % resolution)"' "$WORK/master.out" \
  || fail "message does not name node, object and value"
echo PASS
