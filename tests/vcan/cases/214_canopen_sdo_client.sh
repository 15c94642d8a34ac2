#!/usr/bin/env bash
# vcan-timeout-s: 300
# A third-party CANopen master, python canopen 2.4.1 (SDO client, NMT master,
# PDO configuration reader/writer, EMCY consumer, CiA 402 BaseNode402, a
# LocalNode as the master heartbeat producer), against wmr-sim-drives
# --lockstep: every object of the boot script and of the watchdog read,
# written, read back and restored, the segmented upload of 0x1008, the abort
# codes, NMT, the PDO mapping saved and read back by canopen, a CiA 402
# enable by BaseNode402, the heartbeat loss (EMCY 0x8130, the 0x6007
# reaction), EMCY 0x0000 after the heartbeat is back and after a fault reset.
# tests/hal/test_canopen_third_party_master.py (pytest) says what each test compares.
# Guest relaxations: the consumer time 500 ms (the robot's 50 ms), the
# drive's reaction allowed 250 ms past it, BaseNode402's state timeouts 5 s
# (canopen's 0.8 s): under emulation processes stall for hundreds of ms.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
rated_mnm=12000 # the simulated drives' 0x6076, not their default 10000: canopen must read what the drive says
nodes="$(sed -n 's/^node_id_right *= *\([0-9]*\).*/\1/p' "$CONFIG"),$(sed -n 's/^node_id_left *= *\([0-9]*\).*/\1/p' "$CONFIG")"
start_sim --lockstep --duration 280 --rated-torque-mnm "$rated_mnm"
t0=$(date +%s.%N)
set +e
# pytest (-s: each test's comparison printed; -rA: every test's outcome in the summary)
timeout 240 "$PY" -m pytest -s -rA -p no:cacheprovider "$can_root/tests/hal/test_canopen_third_party_master.py" \
  --iface "$IFACE" --nodes "$nodes" --rated-torque-mnm "$rated_mnm" --consumer-ms 500 --slack-ms 250
rc=$?
set -e
note "canopen master: exit status $rc after $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b-a}') s (guest)"
kill -TERM "$SIM_PID" 2>/dev/null || true
wait "$SIM_PID" 2>/dev/null || true
grep -E "heartbeat event|inject" "$WORK/sim.err" || true # the simulator's word, for the reader only
((rc != 124)) || fail "the canopen master did not finish within 240 s"
((rc == 0)) || fail "python canopen against wmr-sim-drives: pytest exit status $rc (its failures above)"
echo PASS
