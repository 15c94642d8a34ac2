# Shared by the CAN cases tests/vcan/cases/2*_*.sh (sourced, bash). They run
# where vcan0 is up: inside tools/vcan-vm's guest, or on a host with vcan.
#   WMR_BUILD_DIR   build tree with sim/cia402/wmr-sim-drives and hal/wmr-can-master
#                   (default: build/release)
#   WMR_VCAN_IFACE  interface (default vcan0)
set -euo pipefail
can_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if [[ -z "${WMR_BUILD_DIR:-}" ]]; then
  for d in "$can_root/build/release"; do
    if [[ -x "$d/sim/cia402/wmr-sim-drives" && -x "$d/hal/wmr-can-master" ]]; then WMR_BUILD_DIR="$d"; break; fi
  done
fi
: "${WMR_BUILD_DIR:?no build tree with wmr-sim-drives and wmr-can-master: set WMR_BUILD_DIR}"
SIM="$WMR_BUILD_DIR/sim/cia402/wmr-sim-drives"
MASTER="$WMR_BUILD_DIR/hal/wmr-can-master"
IFACE="${WMR_VCAN_IFACE:-vcan0}"
CONFIG="$can_root/config/default.ini"
PY="$can_root/.venv/bin/python"
[[ -x "$PY" ]] || PY=/usr/bin/python3
DBC="$can_root/tools/wmr.dbc"
WORK="$(mktemp -d "${TMPDIR:-/tmp}/wmr-can-case.XXXXXX")"
# the controller's unclean-exit marker (docs/control.md, "Restart safety"):
# the case's own state directory, as systemd's StateDirectory= is the unit's
export STATE_DIRECTORY="$WORK/state"
mkdir -p "$STATE_DIRECTORY"
can_pids=()

can_cleanup() {
  local p
  for p in "${can_pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${can_pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap can_cleanup EXIT

fail() { echo "FAIL: $*" >&2; exit 1; }
note() { echo "-- $*"; }

ip link show "$IFACE" >/dev/null 2>&1 || fail "interface $IFACE is not up (run inside tools/vcan-vm)"

# can_config HEARTBEAT_MS TIMEOUT_MS [RATE_HZ TPDO_TIMEOUT_CYCLES]: $WORK/can.ini =
# config/default.ini with these [drive] heartbeat settings (and loop rate, TPDO timeout). The cases default to a 2 s consumer
# timeout: in an emulated guest on a loaded host a process can stall for
# several hundred ms, which is not what they test (203 tests the heartbeat).
# The drives' consumer of the controller's heartbeat (master_heartbeat_timeout_ms,
# 50 ms on the robot) is relaxed the same way, to CAN_MASTER_HB_TIMEOUT_MS
# (default 2000 ms): emulation forces it, a stalled controller would otherwise
# be quick-stopped by its drives in the middle of a case that tests something else.
# The drives' RPDO deadline (rpdo_timeout_ms, 45 ms on the robot) and SYNC
# watch (1.5 periods; start_sim's --sync-loss-ms) likewise, to
# CAN_RPDO_TIMEOUT_MS (2500) and CAN_SYNC_LOSS_MS (3000): after the heartbeat
# consumer, so that a dead controller is still seen first by the consumer the
# cases 211-213 measure (case 217 tests these two watches).
can_config() {
  local rate_expr="" tpdo_expr="" master_hb="${CAN_MASTER_HB_TIMEOUT_MS:-2000}" rpdo_ms="${CAN_RPDO_TIMEOUT_MS:-2500}"
  if (($# >= 4)); then rate_expr="s/^rate_hz *=.*/rate_hz = $3/"; tpdo_expr="s/^tpdo_timeout_cycles *=.*/tpdo_timeout_cycles = $4/"; fi
  sed -e "s/^heartbeat_ms *=.*/heartbeat_ms = $1/" -e "s/^heartbeat_timeout_ms *=.*/heartbeat_timeout_ms = $2/" \
    -e "s/^master_heartbeat_timeout_ms *=[^;]*/master_heartbeat_timeout_ms = $master_hb /" \
    -e "s/^rpdo_timeout_ms *=[^;]*/rpdo_timeout_ms = $rpdo_ms /" \
    -e "${rate_expr:-s/^\$//}" -e "${tpdo_expr:-s/^\$//}" "$can_root/config/default.ini" >"$WORK/can.ini"
  grep -q "^heartbeat_timeout_ms = $2\$" "$WORK/can.ini" || fail "could not set heartbeat_timeout_ms in $WORK/can.ini"
  grep -q "^master_heartbeat_timeout_ms = $master_hb " "$WORK/can.ini" || fail "could not set master_heartbeat_timeout_ms in $WORK/can.ini"
  grep -q "^rpdo_timeout_ms = $rpdo_ms " "$WORK/can.ini" || fail "could not set rpdo_timeout_ms in $WORK/can.ini"
  CONFIG="$WORK/can.ini"
}
can_config 50 2000

# wait_syncs N LOG PID OUT WHEN: until the candump -L log LOG holds N SYNCs
# (0x080), polled every 0.2 s for at most 300 s (1500 polls); fails if the
# controller PID ends first (its output OUT is shown). WHEN names, in the
# messages, the moment the case waits for.
wait_syncs() {
  local want=$1 log=$2 pid=$3 out=$4 when=$5 n=0 t=0
  while ((n < want)); do
    sleep 0.2; t=$((t + 1))
    kill -0 "$pid" 2>/dev/null || { cat "$out"; fail "controller exited before $when"; }
    ((t < 1500)) || fail "fewer than $want SYNCs in $log after 300 s (waiting for $when)"
    n=$(grep -c ' 080#$' "$log" || true)
  done
}

# drive_bus: the drives on a bus of their own, $WMR_VCAN_DRIVE_IFACE (vcan1),
# which join_buses joins to the controller's $IFACE by the kernel's CAN
# gateway (can-gw, `cangw -A -s A -d B -e`, both ways, with the local echo vcan
# needs; cases 212, 217). Sets SIM_IFACE; fails naming what is missing.
drive_bus() {
  command -v cangw >/dev/null || fail "cangw is not installed (can-utils, tools/debian-packages.txt)"
  SIM_IFACE="${WMR_VCAN_DRIVE_IFACE:-vcan1}"
  [[ "$SIM_IFACE" != "$IFACE" ]] || fail "the drives' interface must differ from the controller's ($IFACE)"
  ip link show "$SIM_IFACE" >/dev/null 2>&1 || fail "interface $SIM_IFACE is not up (the suite brings up vcan0,vcan1)"
  # the module is loaded by tools/vcan-vm's guest (or modprobe on a host)
  [[ -d /sys/module/can_gw ]] || modprobe can-gw 2>/dev/null || true
}

join_buses() {
  cangw -F
  cangw -A -s "$IFACE" -d "$SIM_IFACE" -e || fail "cangw -A $IFACE -> $SIM_IFACE failed (is can-gw loaded?)"
  cangw -A -s "$SIM_IFACE" -d "$IFACE" -e || fail "cangw -A $SIM_IFACE -> $IFACE failed"
}

# start_sim ARGS...: the simulated drives in the background; stdout (JSON
# summary) to $WORK/sim.json, stderr (injections) to $WORK/sim.err. On
# $SIM_IFACE when set (drives on another bus than the controller), else $IFACE.
start_sim() {
  "$SIM" --iface "${SIM_IFACE:-$IFACE}" --config "$CONFIG" --sync-loss-ms "${CAN_SYNC_LOSS_MS:-3000}" "$@" \
    >"$WORK/sim.json" 2>"$WORK/sim.err" &
  can_pids+=($!)
  SIM_PID=$!
  sleep 0.3
  kill -0 "$SIM_PID" 2>/dev/null || { cat "$WORK/sim.err" >&2; fail "wmr-sim-drives did not start"; }
}

# wait_pid PID SECONDS: wait for a background process, failing if it runs longer.
wait_pid() {
  local pid=$1 limit=$2 t=0
  while kill -0 "$pid" 2>/dev/null; do
    sleep 0.1; t=$((t + 1))
    ((t < limit * 10)) || fail "process $pid still running after ${limit}s (blocked?)"
  done
  wait "$pid" || true
}

# start_candump FILE [IFACE]: candump log format (-L) of every frame on the bus
# (IFACE, default $IFACE). It
# writes to tmpfs (/dev/shm) with an 8 MiB socket buffer and reports drops
# (-d): in the emulated guest, writing each line to the 9p-shared file system
# is slow enough for candump's socket queue to overflow.
start_candump() {
  CANDUMP_OUT="$1"
  CANDUMP_TMP="$WORK/candump.tmp"
  if [[ -d /dev/shm && -w /dev/shm ]]; then CANDUMP_TMP="$(mktemp /dev/shm/wmr-candump.XXXXXX)"; fi
  candump -L -d -r 8388608 "${2:-$IFACE}" >"$CANDUMP_TMP" 2>"$WORK/candump.err" &
  can_pids+=($!)
  CANDUMP_PID=$!
  sleep 0.2
}
# stop_candump: SIGTERM (candump flushes its output and exits), wait, move the
# log to FILE; fails if candump dropped frames.
stop_candump() {
  kill -TERM "$CANDUMP_PID" 2>/dev/null || true
  wait "$CANDUMP_PID" 2>/dev/null || true
  mv "$CANDUMP_TMP" "$CANDUMP_OUT"
  if grep -q DROPCOUNT "$WORK/candump.err"; then
    cat "$WORK/candump.err" >&2
    fail "candump dropped frames: the log is incomplete"
  fi
}

# run_master TIMEOUT ARGS...: the master in the foreground, bounded; output in
# $WORK/master.out, exit status in MASTER_RC.
run_master() {
  local limit=$1; shift
  set +e
  timeout "$limit" "$MASTER" --iface "$IFACE" --config "$CONFIG" "$@" >"$WORK/master.out" 2>&1
  MASTER_RC=$?
  set -e
  cat "$WORK/master.out"
  ((MASTER_RC != 124)) || fail "wmr-can-master did not finish within ${limit}s"
}

# json FILE-or-TEXT KEY: a field of a one-line JSON object.
json_field() {
  "$PY" -c 'import json,sys; d=json.loads(sys.argv[1]); v=d
for k in sys.argv[2].split("."): v=v[int(k)] if isinstance(v,list) else v[k]
print(v)' "$1" "$2"
}
master_summary() { sed -n 's/^summary //p' "$WORK/master.out"; }
sim_summary() { tail -n 1 "$WORK/sim.json"; }
# key=value from the master's fault line
fault_field() { sed -n 's/^fault .*\b'"$1"'=\([^ ]*\).*/\1/p' "$WORK/master.out" | head -n 1; }
inject_field() { sed -n 's/.*inject .*\b'"$1"'=\([^ ]*\).*/\1/p' "$WORK/sim.err" | head -n 1; }
