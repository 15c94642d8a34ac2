#!/usr/bin/env bash
# vcan-timeout-s: 500
# The whole system as on a robot, in the vcan guest: the simulated CiA 402
# drives (wmr-sim-drives, lock-step) on vcan0, the controller over SocketCAN
# (--free-run: one period per SYNC) publishing on LCM udpm (the guest's only
# network is lo), the REAL lcm-logger recording. Then every message of the log
# is decoded with the generated Python types: counts at the configured rates
# (1 %), nothing undecodable, and the log's report equal to the run's summary
# (tests/lcm/lcm_logger_e2e.py, docs/logging.md).
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need /usr/bin/lcm-logger ip "$WMR_PYTHON"
sim="$WMR_BUILD_DIR/sim/cia402/wmr-sim-drives"
ctl="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
types="$WMR_BUILD_DIR/lcmtypes/python"
for f in "$sim" "$ctl" "$types/wmr/__init__.py"; do
  [[ -e "$f" ]] || vcan_fail "$f is not built (cmake --build $WMR_BUILD_DIR)"
done
route="$(ip route get 239.255.76.67)"
grep -q ' dev lo ' <<<"$route " || vcan_fail "239.255.76.67 does not route over lo: $route"

# Emulated guest on a shared host: a process can stall for hundreds of ms,
# which is not what this case tests: a 2 s heartbeat consumer timeout (the
# controller's of the drives, and the drives' of the controller), the drives'
# RPDO deadline and SYNC watch after it (2.5 s, 3 s): emulation forces them.
cfg="$WMR_CASE_TMPDIR/sil.ini"
sed -e 's/^heartbeat_timeout_ms *=.*/heartbeat_timeout_ms = 2000/' -e 's/^master_heartbeat_timeout_ms *=[^;]*/master_heartbeat_timeout_ms = 2000 /' -e 's/^tpdo_timeout_cycles *=.*/tpdo_timeout_cycles = 100/' -e 's/^rpdo_timeout_ms *=[^;]*/rpdo_timeout_ms = 2500 /' "$WMR_SOURCE_DIR/config/default.ini" >"$cfg"
grep -q '^heartbeat_timeout_ms = 2000$' "$cfg" || vcan_fail "could not set heartbeat_timeout_ms in $cfg"
grep -q '^rpdo_timeout_ms = 2500 ' "$cfg" || vcan_fail "could not set rpdo_timeout_ms in $cfg"

"$sim" --iface "$WMR_VCAN_IFACE" --config "$cfg" --lockstep --exit-on-stop --duration 400 --sync-loss-ms 3000 \
  >"$WMR_CASE_TMPDIR/sim.json" 2>"$WMR_CASE_TMPDIR/sim.err" &
sim_pid=$!
sleep 0.5
kill -0 "$sim_pid" 2>/dev/null || { cat "$WMR_CASE_TMPDIR/sim.err" >&2; vcan_fail "wmr-sim-drives did not start"; }

# The emulated guest stalls now and then for up to a second while the
# controller's logger goes on publishing; each small datagram costs ~2 KiB of
# socket buffer (truesize), so the default 208 KiB holds only ~100 of them.
# Give lcm-logger 8 MiB (the guest's own kernel; nothing of the host changes),
# and priority over the free-running loop and the simulator, which keep both
# vCPUs busy: starved, LCM's receive queue in lcm-logger overflows and drops
# messages the kernel delivered (seen: 5 % lost with RcvbufErrors = 0).
echo 16777216 >/proc/sys/net/core/rmem_max || vcan_fail "cannot raise net.core.rmem_max in the guest"
artefacts="$WMR_BUILD_DIR/artefacts/lcm/vcan_sil"
udp_stats() { awk '/^Udp:/ { if (h) { for (i = 2; i <= NF; ++i) printf "%s=%s ", k[i], $i; print "" } else { h = 1; for (i = 2; i <= NF; ++i) k[i] = $i } }' /proc/net/snmp; }
echo "udp before: $(udp_stats)"
trap 'echo "udp after: $(udp_stats)"' EXIT
"$WMR_PYTHON" "$WMR_SOURCE_DIR/tests/lcm/lcm_logger_e2e.py" --no-netns --logger-wait 4 \
  --logger-url 'udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608' --logger-prefix 'nice -n -15' --log-dir /dev/shm \
  --loop "$ctl" --loop-args "--plan builtin:paper --hal socketcan:$WMR_VCAN_IFACE --free-run --state-dir $WMR_CASE_TMPDIR" \
  --config "$cfg" --duration 0 --source-dir "$WMR_SOURCE_DIR" --types "$types" \
  --goal-key goal_pose \
  --summary-map "final_pose_est=final_pose_f,goal_pose=goal_pose_f,final_position_error_est_m=final_position_error_m,overruns=loop_overruns,wake_latency_ns.min=wake_latency_min_ns,wake_latency_ns.mean=wake_latency_mean_ns,wake_latency_ns.max=wake_latency_max_ns,rate_hz=loop_rate_hz,mode=scaling_mode" \
  --tolerance "wake_latency_ns.mean=0.05" \
  --artefacts "$artefacts" || {
  echo "-- wmr-sim-drives stderr:"; cat "$WMR_CASE_TMPDIR/sim.err"
  echo "-- wmr-sim-drives stdout:"; cat "$WMR_CASE_TMPDIR/sim.json"
  vcan_fail "log check failed (artefacts: $artefacts)"
}
"$WMR_PYTHON" - "$artefacts/log-summary.json" <<'PY' || vcan_fail "the log counts no CAN frames"
import json, sys
bus = json.load(open(sys.argv[1]))["bus"]
print("bus counters in the log:", bus)
sys.exit(0 if bus["tx_frames"] > 0 and bus["rx_frames"] > 0 else 1)
PY
echo PASS
