#!/usr/bin/env bash
# vcan-timeout-s: 300
# A drive whose 0x6076 motor rated torque differs from the configuration fails
# the boot, with a message naming node, object and value; the master exits
# (status 1) instead of enabling it.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --duration 20 --rated-torque-mnm 12000
run_master 30 --free-run --cycles 100
((MASTER_RC == 1)) || fail "master exit status $MASTER_RC (1: start failed expected)"
grep -q 'text="node 1: 0x6076 motor rated torque is 12000 mN m, \[drive\] rated_torque_nm says 10000 mN m"' "$WORK/master.out" \
  || fail "message does not name node, object and value"
echo PASS
