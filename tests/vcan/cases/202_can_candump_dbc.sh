#!/usr/bin/env bash
# vcan-timeout-s: 300
# A candump log of a short lock-step run (boot, 300 cycles, an EMCY fault on
# each drive, stop) decodes with tools/wmr.dbc through cantools: every frame known;
# node 1's SDO requests are docs/can.md's boot table, byte for byte.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
start_candump "$WORK/candump.log"
start_sim --lockstep --exit-on-stop --duration 60 --fault 1:0.3:3210
run_master 60 --free-run --cycles 400 --torque 0.5,-0.5 --after-fault 20
((MASTER_RC == 3)) || fail "master exit status $MASTER_RC (3: the injected fault)"
wait_pid "$SIM_PID" 20
sleep 0.2
stop_candump
n=$(wc -l <"$WORK/candump.log")
note "candump lines: $n"
((n > 1500)) || fail "candump log has only $n lines"
# tests/hal/test_candump_dbc.py and test_boot_table.py (pytest, -s: the tables;
# -rfE: the failures' messages in the summary) say what each test compares
"$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_candump_dbc.py" -k "not test_decoder_rejects" --dbc "$DBC" \
  --candump-log "$WORK/candump.log" \
  --require NMT,SYNC,EMCY_2,TPDO1_1,TPDO1_2,TPDO2_1,TPDO2_2,RPDO1_1,RPDO1_2,SDO_RX_1,SDO_RX_2,SDO_TX_1,SDO_TX_2,HEARTBEAT_1,HEARTBEAT_2 \
  >"$WORK/decode.txt" || { cat "$WORK/decode.txt"; fail "frames the DBC does not know, or a message missing from the log"; }
cat "$WORK/decode.txt"
# docs/can.md's boot table, byte for byte: node 1's SDO requests of this (default) boot
"$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_boot_table.py" --dbc "$DBC" \
  --can-doc "$can_root/docs/can.md" --boot-log "$WORK/candump.log" \
  --master-heartbeat-timeout-ms="$(sed -n 's/^master_heartbeat_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")" \
  --rpdo-timeout-ms="$(sed -n 's/^rpdo_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")" >"$WORK/table.txt" \
  || { cat "$WORK/table.txt"; fail "node 1's boot differs from docs/can.md's table"; }
grep -E '^requests [0-9]+, documented' "$WORK/table.txt"
if [[ -n "${WMR_CAN_ARTIFACTS:-}" ]]; then mkdir -p "$WMR_CAN_ARTIFACTS" && cp "$WORK/candump.log" "$WMR_CAN_ARTIFACTS/202_candump.log"; fi
echo PASS
