#!/usr/bin/env bash
# vcan-timeout-s: 900
# The time-optimal mode (docs/time-optimal.md) over vcan, on the paper's path, torque-bound
# variant (0.5 s ramps, 3.6 s nominal, docs/path.md), planned and run with
# config/fast.ini (speed/acceleration caps above what the nominal plan itself
# asks; docs/time-optimal.md). wmr-controller --hal socketcan:vcan0 --free-run
# against wmr-sim-drives --lockstep (seed 1, default noise, 5 % uncertainty),
# once in paper mode and once in time-optimal mode. Asserts: the time-optimal
# run is >= 15 % shorter than the paper-eta run and <= 1.06 x the planner's
# time-optimal duration, commands no torque outside the limits and clips none,
# and ends with a final position and heading error no worse than the paper-eta
# run's; each vcan run's final error is the in-process wmr-sil's within 1 mm.
source "$(dirname "${BASH_SOURCE[0]}")/../../hal/vcan_lib.sh"
PLAN_TOOL="$WMR_BUILD_DIR/tools/planner/wmr-plan"
SIL="$WMR_BUILD_DIR/tools/sil/wmr-sil"
CTL="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
for x in "$PLAN_TOOL" "$SIL" "$CTL"; do [[ -x "$x" ]] || fail "$x is not built"; done
fast_ini="$can_root/config/fast.ini"
[[ -f "$fast_ini" ]] || fail "$fast_ini missing"
# the controller: vcan_lib's relaxed-heartbeat copy of default.ini ($CONFIG) with fast.ini's caps
ctl_ini="$WORK/can_fast.ini"
speed="$(sed -n 's/^max_speed_m_s *= *\([0-9.]*\).*/\1/p' "$fast_ini")"
accel="$(sed -n 's/^max_accel_m_s2 *= *\([0-9.]*\).*/\1/p' "$fast_ini")"
[[ -n "$speed" && -n "$accel" ]] || fail "$fast_ini: max_speed_m_s / max_accel_m_s2 not found"
sed -e "s/^max_speed_m_s *=.*/max_speed_m_s = $speed/" -e "s/^max_accel_m_s2 *=.*/max_accel_m_s2 = $accel/" "$CONFIG" >"$ctl_ini"
grep -q "^max_speed_m_s = $speed\$" "$ctl_ini" && grep -q "^max_accel_m_s2 = $accel\$" "$ctl_ini" \
  || fail "could not set the caps in $ctl_ini"
note "controller caps: max_speed_m_s $speed, max_accel_m_s2 $accel (config/fast.ini)"
"$PLAN_TOOL" --config "$fast_ini" --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 --duration 3.6 --out "$WORK/tb.bin" >"$WORK/plan.out" \
  || { cat "$WORK/plan.out"; fail "wmr-plan failed"; }
grep -E "^duration," "$WORK/plan.out"
for mode in paper time-optimal; do
  "$SIL" --config "$ctl_ini" --plan "$WORK/tb.bin" --mode "$mode" --seed 1 --noise default --uncertainty 5 \
    --json "$WORK/sil_$mode.json" >"$WORK/sil_$mode.out" 2>&1 || { cat "$WORK/sil_$mode.out"; fail "wmr-sil $mode failed"; }
  note "in-process $mode: $(grep -E '^run duration' "$WORK/sil_$mode.out")"
  start_sim --lockstep --exit-on-stop --duration 800 --seed 1 --noise default --uncertainty 5 --substeps 2 \
    --start-pose 0,0,0 --summary "$WORK/simsum_$mode.json"
  set +e
  timeout 800 "$CTL" --plan "$WORK/tb.bin" --config "$ctl_ini" --mode "$mode" --hal "socketcan:$IFACE" --free-run \
    --no-log --summary-json "$WORK/ctl_$mode.json" >"$WORK/ctl_$mode.out" 2>&1
  ctl_rc=$?
  set -e
  grep -v -E "^  (<|>=) " "$WORK/ctl_$mode.out" | tail -n 8
  ((ctl_rc == 0)) || fail "wmr-controller ($mode) exit status $ctl_rc"
  wait_pid "$SIM_PID" 30
done
"$PY" - "$WORK" <<'PYEOF' || fail "acceptance over vcan not met"
import json, math, os, sys
w = sys.argv[1]
ok = True
res = {}
for mode in ("paper", "time-optimal"):
    sil = json.load(open(os.path.join(w, "sil_%s.json" % mode)))
    ctl = json.load(open(os.path.join(w, "ctl_%s.json" % mode)))
    sim = json.loads(open(os.path.join(w, "simsum_%s.json" % mode)).read())
    goal = sil["goal"]
    ex, ey = sim["x_m"] - goal[0], sim["y_m"] - goal[1]
    eth = math.degrees(math.remainder(sim["theta_rad"] - goal[2], 2 * math.pi))
    res[mode] = dict(run=ctl["run_duration_s"], peak=ctl["max_abs_torque_nm"], sat=ctl["saturated_cycles"],
                     e=math.hypot(ex, ey), eth=eth, state=ctl["run_state"], fault=ctl["fault"],
                     t_opt=sil["duration_optimal_s"], lim=min(sil["tau_max_nm"], -sil["tau_min_nm"]))
    d = math.hypot(ex - sil["final_error_x_m"], ey - sil["final_error_y_m"])
    print("%-12s vcan: run %.3f s, peak %.3f N m, %d clipped, final (%.3f, %.3f) mm %.4f deg, %s %s | in-process: run %.3f s, "
          "final (%.3f, %.3f) mm; difference %.3f mm (bound 1 mm)" % (
              mode, ctl["run_duration_s"], ctl["max_abs_torque_nm"], ctl["saturated_cycles"], 1e3 * ex, 1e3 * ey, eth,
              ctl["run_state"], ctl["fault"], sil["run_duration_s"], 1e3 * sil["final_error_x_m"],
              1e3 * sil["final_error_y_m"], 1e3 * d))
    if d > 1e-3:
        print("FAIL %s: vcan and in-process final errors differ by %.3f mm" % (mode, 1e3 * d)); ok = False
    if ctl["run_state"] != "DONE" or ctl["fault"] != "NONE":
        print("FAIL %s: ended %s, fault %s" % (mode, ctl["run_state"], ctl["fault"])); ok = False
p, t = res["paper"], res["time-optimal"]
gain = 1 - t["run"] / p["run"]
over = t["run"] / t["t_opt"] - 1
print("time-optimal %.1f %% shorter than paper-eta (>= 15 %%), %.2f %% over the planner's %.3f s (<= 6 %%)" % (
    100 * gain, 100 * over, t["t_opt"]))
checks = [(gain >= 0.15, "15 % shorter"), (over <= 0.06, "within 6 % of the planner's optimum"),
          (t["peak"] <= t["lim"], "no command outside the limits (peak %.3f N m)" % t["peak"]),
          (t["sat"] == 0, "no clipped cycle (%d)" % t["sat"]),
          (t["e"] <= p["e"], "final position error %.3f <= %.3f mm" % (1e3 * t["e"], 1e3 * p["e"])),
          (abs(t["eth"]) <= abs(p["eth"]), "final heading error %.4f <= %.4f deg" % (abs(t["eth"]), abs(p["eth"])))]
for c, what in checks:
    print(("ok   " if c else "FAIL ") + what)
    ok = ok and c
sys.exit(0 if ok else 1)
PYEOF
echo PASS
