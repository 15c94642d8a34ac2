# Every requested vcan interface exists, is a CAN device (ARPHRD_CAN 280, kind
# vcan) and is up; lo is up with multicast; no other network device exists
# (the guest and the namespace are off the network).
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need ip

for i in ${WMR_VCAN_IFACES//,/ }; do
  [[ -d "/sys/class/net/$i" ]] || vcan_fail "$i: no such interface (have: $(ls /sys/class/net | tr '\n' ' '))"
  type="$(cat "/sys/class/net/$i/type")"
  [[ "$type" == 280 ]] || vcan_fail "$i: link type $type, expected 280 (ARPHRD_CAN)"
  details="$(ip -details link show dev "$i")"
  grep -qw vcan <<<"$details" || vcan_fail "$i: not of kind vcan: $details"
  flags="$(cat "/sys/class/net/$i/flags")"
  (( flags & 0x1 )) || vcan_fail "$i: not up (flags $flags): $details"
  echo "ok: $i is vcan and up"
done

lo_flags="$(cat /sys/class/net/lo/flags)"
(( lo_flags & 0x1 )) || vcan_fail "lo: not up (flags $lo_flags)"
(( lo_flags & 0x1000 )) || vcan_fail "lo: multicast off (flags $lo_flags)"

if [[ "${WMR_VCAN_VM:-}" == guest || "${WMR_VCAN_VM:-}" == netns ]]; then
  for d in /sys/class/net/*; do
    n="${d##*/}"
    [[ "$n" == lo || ",$WMR_VCAN_IFACES," == *",$n,"* ]] || vcan_fail "network device '$n' exists; the ${WMR_VCAN_VM} must have only lo and $WMR_VCAN_IFACES"
  done
  echo "ok: only lo and $WMR_VCAN_IFACES (${WMR_VCAN_VM})"
fi
