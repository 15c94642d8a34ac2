#!/usr/bin/env bash
# vcan-timeout-s: 300
# Drive 0 raises EMCY 0x2310 and goes to Fault at plant time 0.2 s: the master
# reports EMCY + DRIVE_FAULT for drive 0 within 2 cycles and quick-stops drive 1.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --exit-on-stop --duration 60 --fault 0:0.2
run_master 60 --free-run --cycles 2000 --torque 1.0,1.0 --after-fault 30
((MASTER_RC == 3)) || fail "master exit status $MASTER_RC (3: fault expected)"
flags=$(fault_field flags); mask=$(fault_field drive_mask); emcy=$(fault_field emcy)
((flags & 0x0002)) || fail "EMCY flag not set: flags=$flags"
[[ "$mask" == 0x1 ]] || fail "drive mask $mask, expected 0x1"
[[ "$emcy" == 0x2310,0x0000 ]] || fail "emcy codes $emcy"
s_inj=$(inject_field sync); s_fault=$(fault_field sync)
note "EMCY at SYNC $s_inj, fault reported at SYNC $s_fault"
((s_fault - s_inj >= 0 && s_fault - s_inj <= 2)) || fail "fault $((s_fault - s_inj)) cycles after the EMCY (bound 2)"
wait_pid "$SIM_PID" 20
j="$(sim_summary)"; echo "$j"
[[ "$(json_field "$j" power.0)" == "Fault" ]] || fail "drive 0 should stay in Fault: $j"
[[ "$(json_field "$j" power.1)" == "Switch on disabled" ]] || fail "drive 1 not stopped: $j"
echo PASS
