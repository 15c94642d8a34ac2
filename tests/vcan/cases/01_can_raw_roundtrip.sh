# A frame sent with cansend is received by candump and by a CAN_RAW socket;
# frames sent from CAN_RAW sockets (standard and extended id) reach candump
# and a filtered CAN_RAW receiver, which drops the id it did not ask for.
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need candump cansend "$WMR_PYTHON"
iface="$WMR_VCAN_IFACE"
dump="$WMR_CASE_TMPDIR/candump.log"

candump -L "$iface" >"$dump" &
# candump has no readiness signal: send until it has seen one frame.
dump_has() { grep -q " $iface $1\$" "$dump"; }
sent_probe() { cansend "$iface" 7FF#01 && dump_has '7FF#01'; }
vcan_wait_for 20 sent_probe || vcan_fail "candump on $iface saw nothing of 'cansend $iface 7FF#01' in 20 s: $(cat "$dump")"

# The checker touches the ready file once its CAN_RAW sockets are bound;
# then the cansend frame it waits for is sent.
export WMR_CAN_READY_FILE="$WMR_CASE_TMPDIR/py-ready"
ready() { [[ -f "$WMR_CAN_READY_FILE" ]]; }
"$WMR_PYTHON" "$WMR_SOURCE_DIR/tests/vcan/can_raw_check.py" "$iface" &
py=$!
vcan_wait_for 30 ready || vcan_fail "can_raw_check.py did not bind a CAN_RAW socket on $iface in 30 s"
cansend "$iface" 123#DEADBEEF
py_rc=0
wait "$py" || py_rc=$?
((py_rc == 0)) || vcan_fail "can_raw_check.py failed (exit code $py_rc)"

for f in '123#DEADBEEF' '321#0102030405060708' '1ABCDEF0#CAFE'; do
  vcan_wait_for 5 dump_has "$f" || vcan_fail "candump on $iface did not log $f; it logged: $(cat "$dump")"
  echo "ok: candump logged $f"
done
