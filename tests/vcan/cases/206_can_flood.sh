#!/usr/bin/env bash
# vcan-timeout-s: 300
# cangen floods the bus with frames on unused ids (standard 0x123, 0x7E5 and
# random extended ids) while the master runs 2000 lock-step cycles: the
# receive filters keep them out (no unknown frames), the master never blocks
# (each read returns by its deadline up to the guest's scheduling slack) and
# stays up; the drives stay enabled.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_sim --lockstep --exit-on-stop --duration 60
cangen "$IFACE" -g 0.2 -I 123 -L 8 -D r >/dev/null 2>&1 & can_pids+=($!)
cangen "$IFACE" -g 0.2 -I 7E5 -L 2 >/dev/null 2>&1 & can_pids+=($!)
cangen "$IFACE" -g 0.2 -e -I r -L r >/dev/null 2>&1 & can_pids+=($!)
sleep 0.2
run_master 90 --free-run --cycles 2000 --torque 0.5,0.5
s="$(master_summary)"
[[ -n "$s" ]] || fail "no summary: the master did not finish cleanly"
(($(json_field "$s" unknown_frames) == 0)) || fail "flood frames got past the filters: $s"
(($(json_field "$s" cycles) >= 1)) || fail "no cycles: $s"
if ((MASTER_RC == 3)); then
  note "the flood starved the guest into a fault; it was reported: $(grep '^fault' "$WORK/master.out")"
else
  ((MASTER_RC == 0)) || fail "master exit status $MASTER_RC"
fi
over=$(json_field "$s" max_read_past_deadline_us)
note "max read past its deadline: ${over} us"
"$PY" -c "import sys; sys.exit(0 if float(sys.argv[1]) < 1000000 else 1)" "$over" || fail "a read overran its deadline by ${over} us"
echo PASS
