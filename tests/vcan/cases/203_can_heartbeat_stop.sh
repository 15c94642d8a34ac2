#!/usr/bin/env bash
# vcan-timeout-s: 300
# Drive 1 stops its heartbeat at plant time 0.3 s (default heartbeat settings:
# producer 50 ms, consumer timeout 150 ms). The master (lock-step, free-run)
# reports HEARTBEAT for drive 1, quick-stops both drives and never blocks.
# Bound (docs/can.md): the silence it reports is more than the timeout and at
# most the timeout + one cycle; from the injection, at most timeout + one
# cycle (the last heartbeat was sent before it) and at least timeout - 50 ms.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
can_config 50 150
start_sim --lockstep --exit-on-stop --duration 60 --heartbeat-stop 1:0.3
run_master 60 --free-run --cycles 100000 --torque 0.5,0.5
((MASTER_RC == 3)) || fail "master exit status $MASTER_RC (3: fault expected)"
flags=$(fault_field flags); mask=$(fault_field drive_mask)
((flags & 0x0004)) || fail "HEARTBEAT flag not set: flags=$flags"
[[ "$mask" == 0x2 ]] || fail "drive mask $mask, expected 0x2 (node 2 only)"
grep -q 'text="node 2: no heartbeat (id 0x702) for' "$WORK/master.out" || fail "fault text does not name node 2"
silence_ms=$(sed -n 's/.*no heartbeat (id 0x702) for \([0-9]*\) ms.*/\1/p' "$WORK/master.out" | head -n 1)
s="$(master_summary)"
cycle_ms=$("$PY" -c "import sys; print(int(float(sys.argv[1]) / 1000 + 1))" "$(json_field "$s" max_cycle_us)")
t_inj=$(inject_field mono_ns); t_fault=$(fault_field mono_ns)
dt_ms=$(( (t_fault - t_inj) / 1000000 ))
note "heartbeat stopped -> fault after ${dt_ms} ms; reported silence ${silence_ms} ms; longest cycle ${cycle_ms} ms"
((silence_ms >= 150)) || fail "reported silence ${silence_ms} ms (whole ms, rounded down) is not past the 150 ms timeout"
((silence_ms <= 150 + cycle_ms)) || fail "reported silence ${silence_ms} ms > timeout + longest cycle (${cycle_ms} ms)"
((dt_ms >= 100)) || fail "fault ${dt_ms} ms after the stop: earlier than timeout - heartbeat period"
((dt_ms <= 150 + cycle_ms)) || fail "fault ${dt_ms} ms after the stop: later than timeout + longest cycle"
wait_pid "$SIM_PID" 20
j="$(sim_summary)"; echo "$j"
[[ "$(json_field "$j" power.0)" == "Switch on disabled" ]] || fail "healthy drive not stopped: $j"
echo PASS
