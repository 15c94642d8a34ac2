# Helpers for tests/vcan/cases/*.sh: `source "$WMR_SOURCE_DIR/tests/vcan/lib.sh"`.
# Sets -euo pipefail; every failure names what was checked and what was seen.

set -euo pipefail

vcan_fail() { echo "FAILED: $*" >&2; exit 1; }

# vcan_need CMD...: a missing tool fails the case (never skips it).
vcan_need() {
  local c
  for c in "$@"; do
    command -v "$c" >/dev/null 2>&1 || vcan_fail "'$c' is not installed (add its package to tools/debian-packages.txt)"
  done
}

# vcan_wait_for SECONDS COMMAND...: retries COMMAND every 0.2 s until it
# succeeds; fails after SECONDS.
vcan_wait_for() {
  local limit_s="$1"; shift
  local end_s=$((SECONDS + limit_s))
  until "$@"; do
    ((SECONDS < end_s)) || return 1
    sleep 0.2
  done
}

# Python for the cases: Debian's, as the house rules say.
WMR_PYTHON=/usr/bin/python3
