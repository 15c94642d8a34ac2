#!/bin/sh
# expect_refused.sh STATUS TEXT PROGRAM ARGS...: PROGRAM ARGS exits with STATUS
# and prints TEXT (a fixed string) on stdout or stderr.
status=$1 text=$2
shift 2
out=$("$@" 2>&1)
got=$?
printf '%s\n' "$out"
if [ "$got" -ne "$status" ]; then
  echo "expect_refused: exit status $got, expected $status" >&2
  exit 1
fi
if ! printf '%s\n' "$out" | grep -qF -- "$text"; then
  echo "expect_refused: output lacks: $text" >&2
  exit 1
fi
