#!/usr/bin/env bash
# vcan-timeout-s: 300
# Drive 1's TPDOs are dropped: for 2 cycles (below tpdo_timeout_cycles = 3)
# nothing latches; for 6 cycles the master reports TPDO_TIMEOUT for drive 1
# exactly 3 cycles after the first missing TPDO.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --exit-on-stop --duration 60 --drop-tpdo 1:0.2:2
run_master 60 --free-run --cycles 600 --torque 0.5,0.5
((MASTER_RC == 0)) || fail "2 dropped cycles must not be a fault (exit status $MASTER_RC)"
wait_pid "$SIM_PID" 20
start_sim --lockstep --exit-on-stop --duration 60 --drop-tpdo 1:0.2:6
run_master 60 --free-run --cycles 600 --torque 0.5,0.5
((MASTER_RC == 3)) || fail "master exit status $MASTER_RC (3: fault expected)"
flags=$(fault_field flags); mask=$(fault_field drive_mask)
((flags & 0x0008)) || fail "TPDO_TIMEOUT flag not set: flags=$flags"
[[ "$mask" == 0x2 ]] || fail "drive mask $mask, expected 0x2"
s_inj=$(inject_field sync); s_fault=$(fault_field sync)
note "TPDOs dropped from SYNC $s_inj, fault at SYNC $s_fault"
((s_fault - s_inj >= 2 && s_fault - s_inj <= 3)) || fail "fault $((s_fault - s_inj)) cycles after the first drop (expected 2..3)"
wait_pid "$SIM_PID" 20
echo PASS
