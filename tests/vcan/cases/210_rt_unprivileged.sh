# vcan-timeout-s: 240
# The real-time loop needs no privileges, only the resource limits that
# wmr-controller.service sets (docs/deploy.md, "Sandboxing"): as an
# unprivileged user with no capabilities and no new privileges, under the
# unit's LimitRTPRIO and LimitMEMLOCK, --rt gets SCHED_FIFO at [loop]
# rt_priority and mlockall without a warning, and the paper's path completes.
# Without the limits the same run warns for both: the check can fail. Runs in
# the guest because its root may raise the limits (CAP_SYS_RESOURCE), which a
# container's root may not.
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need prlimit setpriv
unit="$WMR_SOURCE_DIR/tools/deploy/wmr-controller.service"
rtprio="$(sed -n 's/^LimitRTPRIO=//p' "$unit")"
memlock="$(sed -n 's/^LimitMEMLOCK=//p' "$unit")"
[[ "$rtprio" =~ ^[0-9]+$ && "$memlock" == infinity ]] || vcan_fail "unit limits: LimitRTPRIO='$rtprio' LimitMEMLOCK='$memlock'"
ctl="$WMR_BUILD_DIR/firmware/src/app/wmr-controller"
work="$(mktemp -d)"; chmod 0777 "$work"
trap 'rm -rf "$work"' EXIT
unpriv=(setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all --bounding-set=-all --no-new-privs)
args=(--config "$WMR_SOURCE_DIR/config/default.ini" --plan builtin:paper --hal ideal --free-run --rt --no-log
      --summary-json "$work/summary.json")

rc=0
prlimit --rtprio="$rtprio" --memlock=unlimited "${unpriv[@]}" "$ctl" "${args[@]}" >"$work/with.txt" 2>&1 || rc=$?
cat "$work/with.txt"
((rc == 0)) || vcan_fail "with the unit's limits: exit status $rc"
grep -q 'plan completed' "$work/with.txt" || vcan_fail "with the unit's limits: the plan was not completed"
if grep -q 'not permitted' "$work/with.txt"; then
  vcan_fail "with LimitRTPRIO=$rtprio and LimitMEMLOCK=infinity, --rt still warns: $(grep 'not permitted' "$work/with.txt")"
fi
echo "ok: unprivileged, no capabilities, LimitRTPRIO=$rtprio LimitMEMLOCK=infinity: SCHED_FIFO and mlockall without a warning"

rc=0
prlimit --rtprio=0 --memlock=65536 "${unpriv[@]}" "$ctl" "${args[@]}" >"$work/without.txt" 2>&1 || rc=$?
n="$(grep -c 'not permitted' "$work/without.txt" || true)"
((n == 2)) || vcan_fail "without the limits, expected the SCHED_FIFO and the mlockall warnings, saw $n: $(cat "$work/without.txt")"
echo "ok: without the limits both are refused ($n warnings), as the check expects"
echo PASS
