#!/usr/bin/env bash
# vcan-timeout-s: 600
# The fault-injection SIL campaign (docs/faults.md): tools/fault-campaign
# runs every row (delayed, dropped, duplicated and reordered TPDOs, a drive
# fault, an encoder glitch, heartbeat loss, bus floods) against the simulated
# drives in lock-step on vcan0 and prints the fault table; the boot rows: a
# drive that rejects the mode, one that does not follow (bit 12), a warning EMCY
# during the boot, a drive reboot during the SDO script; the controller-loss
# rows: the controller SIGKILLed, SIGSTOPped, the bus cut (drives on vcan1
# joined to vcan0 by can-gw), judged by the drives' reaction on their bus.
# Fails when any row
# misses its bound, commands torque after detection, or (rows that must not
# trip) faults or tracks more than 1 mm off the no-fault baseline.
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need candump cangen cangw ip
for x in sim/cia402/wmr-sim-drives firmware/src/app/wmr-controller tools/planner/wmr-plan; do
  [[ -x "$WMR_BUILD_DIR/$x" ]] || vcan_fail "$WMR_BUILD_DIR/$x is not built"
done
# the judge first, on synthetic logs with known faults: it must reject them
"$WMR_PYTHON" "$WMR_SOURCE_DIR/tools/fault-campaign" --selftest
"$WMR_PYTHON" "$WMR_SOURCE_DIR/tools/fault-campaign" --build-dir "$WMR_BUILD_DIR" --source-dir "$WMR_SOURCE_DIR" \
  --iface "${WMR_VCAN_IFACE:-vcan0}" --drive-iface vcan1 --work "$WMR_CASE_TMPDIR/campaign"
echo PASS
