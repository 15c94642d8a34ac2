# LCM's default transport works here and stays here: UDP multicast to
# 239.255.76.67:7667 (LCM's default udpm address) with TTL 0 routes over lo
# and is received by a socket that joined the group the way LCM does
# (interface INADDR_ANY, chosen by the route).
source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"
vcan_need ip "$WMR_PYTHON"

route="$(ip route get 239.255.76.67)"
grep -q ' dev lo ' <<<"$route " || vcan_fail "239.255.76.67 does not route over lo: $route"
echo "ok: $route"

"$WMR_PYTHON" - <<'PY'
import socket
import struct
import sys

GROUP, PORT = "239.255.76.67", 7667
rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
rx.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
rx.bind(("", PORT))
rx.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
              struct.pack("=4s4s", socket.inet_aton(GROUP), socket.inet_aton("0.0.0.0")))
rx.settimeout(10.0)

tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
tx.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
payload = b"wmr-vcan-multicast-check"
tx.sendto(payload, (GROUP, PORT))
try:
    data, sender = rx.recvfrom(1500)
except socket.timeout:
    sys.exit(f"FAILED: nothing received on {GROUP}:{PORT} within 10 s")
if data != payload:
    sys.exit(f"FAILED: received {data!r} from {sender}, sent {payload!r}")
print(f"ok: {len(data)} bytes to {GROUP}:{PORT} received from {sender[0]}")
PY
