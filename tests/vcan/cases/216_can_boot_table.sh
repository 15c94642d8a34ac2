#!/usr/bin/env bash
# vcan-timeout-s: 300
# The drive description on the real bus: node 1 with a fixed (read-only) PDO
# mapping, a rated torque of 12 N m (0x6076), 4096 encoder increments per
# revolution (the loop counts 16384) and docs/can.md's two example extra SDO
# writes, node 2 as by default. From the candump log: every frame
# decodes with tools/wmr.dbc; node 1's SDO requests are docs/can.md's boot
# table with the fixed-mapping rows and the extra writes, byte for byte, each
# answered; the target torque per mille follows each drive's own 0x6076
# (0.5 N m: 42 per mille of 12 N m on node 1, 50 of 10 N m on node 2); the
# master reports node 1's position in the loop's counts (4 x the drive's).
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
sed -e 's/^pdo_mapping_right = dynamic/pdo_mapping_right = fixed/' \
  -e 's/^encoder_counts_per_rev_right = 0/encoder_counts_per_rev_right = 4096/' \
  -e 's/^sdo_write_right_1 = none/sdo_write_right_1 = 0x6072:00 2 3200\nsdo_write_right_2 = 0x605A:00 2 2/' \
  "$CONFIG" >"$WORK/desc.ini"
grep -q '^pdo_mapping_right = fixed' "$WORK/desc.ini" || fail "could not set pdo_mapping_right in $WORK/desc.ini"
grep -q '^encoder_counts_per_rev_right = 4096' "$WORK/desc.ini" || fail "could not set encoder_counts_per_rev_right"
grep -q '^sdo_write_right_2 = 0x605A:00 2 2' "$WORK/desc.ini" || fail "could not set sdo_write_right_2 in $WORK/desc.ini"
CONFIG="$WORK/desc.ini"
start_candump "$WORK/candump.log"
start_sim --lockstep --exit-on-stop --duration 60 --fixed-mapping 0 --rated-torque-mnm 0:12000
run_master 60 --free-run --cycles 300 --torque 0.5,0.5
((MASTER_RC == 0)) || fail "master exit status $MASTER_RC (0 expected: the description fits the drives)"
wait_pid "$SIM_PID" 20
sleep 0.2
stop_candump
# tests/hal/test_candump_dbc.py and test_boot_table.py (pytest, -s: the tables;
# -rfE: the failures' messages in the summary) say what each test compares
"$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_candump_dbc.py" -k "not test_decoder_rejects" --dbc "$DBC" \
  --candump-log "$WORK/candump.log" >"$WORK/decode.txt" \
  || { cat "$WORK/decode.txt"; fail "frames the DBC does not know"; }
grep -E '^frames [0-9]+, decoded' "$WORK/decode.txt"
"$PY" -m pytest -s -q -rfE -p no:cacheprovider "$can_root/tests/hal/test_boot_table.py" --dbc "$DBC" \
  --can-doc "$can_root/docs/can.md" --boot-log "$WORK/candump.log" --fixed --extra \
  --master-heartbeat-timeout-ms="$(sed -n 's/^master_heartbeat_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")" \
  --rpdo-timeout-ms="$(sed -n 's/^rpdo_timeout_ms *= *\([0-9]*\).*/\1/p' "$CONFIG")" >"$WORK/table.txt" \
  || { cat "$WORK/table.txt"; fail "node 1's boot differs from docs/can.md's table"; }
grep -E '^requests [0-9]+, documented' "$WORK/table.txt"
grep -qE '^ *[0-9]+ 601#2B726000800C0000 ' "$WORK/table.txt" || fail "the extra write of 0x6072 is not in the log"
# the target torque of every enabled command (controlword 0x000F, torque not 0)
"$PY" - "$WORK/candump.log" <<'PYEOF' || fail "target torque does not follow the drives' 0x6076"
import re, sys
want = {0x201: 42, 0x202: 50}
seen = {k: {} for k in want}
for line in open(sys.argv[1], encoding="ascii"):
    m = re.match(r"^\(\S+\)\s+\S+\s+(20[12])#([0-9A-F]{8})$", line.strip())
    if not m:
        continue
    d = bytes.fromhex(m.group(2))
    cw, tq = int.from_bytes(d[0:2], "little"), int.from_bytes(d[2:4], "little", signed=True)
    if cw == 0x000F and tq != 0:
        seen[int(m.group(1), 16)][tq] = seen[int(m.group(1), 16)].get(tq, 0) + 1
for cob, pm in want.items():
    print(f"RPDO1 0x{cob:03X}: target torque per mille {seen[cob]} (expected {pm})")
    if set(seen[cob]) != {pm} or seen[cob][pm] < 200:
        sys.exit(1)
PYEOF
# node 1 counts 4096 per revolution: its TPDO1 position is a quarter of the
# loop's counts the master reports; both wheels had about the same torque
# (0.504 and 0.5 N m), so about the same travel in the loop's counts
s0=$(json_field "$(master_summary)" position_counts.0)
s1=$(json_field "$(master_summary)" position_counts.1)
p1=$(sed -n 's/^([^)]*) [^ ]* 181#....\(........\)$/\1/p' "$WORK/candump.log" | tail -n 1)
p1=$("$PY" -c 'import sys; print(int.from_bytes(bytes.fromhex(sys.argv[1]), "little", signed=True))' "$p1")
note "node 1: last TPDO1 position $p1 (drive increments), master $s0 (loop counts); node 2: master $s1"
((s1 > 100)) || fail "node 2 moved only $s1 counts"
((s0 * 100 > s1 * 95 && s0 * 100 < s1 * 105)) || fail "node 1 at $s0 loop counts, node 2 at $s1: not converted from 4096"
# (the last TPDO1 comes from the stop cycles after the master's last feedback:
# a few counts more, 5 % allowed, plus 4 for the drive's truncation to increments)
((p1 * 4 - s0 <= s0 / 20 + 4 && s0 - p1 * 4 <= s0 / 20 + 4)) || fail "node 1's drive position $p1 x 4 is not the master's $s0"
if [[ -n "${WMR_CAN_ARTIFACTS:-}" ]]; then mkdir -p "$WMR_CAN_ARTIFACTS" && cp "$WORK/candump.log" "$WMR_CAN_ARTIFACTS/216_candump.log"; fi
echo PASS
