#!/usr/bin/python3
"""CAN_RAW round trip on one interface (tests/vcan/cases/01_can_raw_roundtrip.sh).

Binds a receiver filtered to ids 0x123 and 0x321 (standard) and 0x1ABCDEF0
(extended), touches $WMR_CAN_READY_FILE, then expects:
  1. 0x123 DE AD BE EF from cansend (sent by the case once ready),
  2. 0x321 01..08 and 0x1ABCDEF0 CA FE from its own sender socket, while a
     0x322 frame sent between them never reaches the filtered receiver.
Exit code 0 on success; 1 with the frame seen or missing on failure.
"""
import os
import socket
import struct
import sys

# tools/python from this file's path: the source tree, also in the vcan guest (docs/architecture.md)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools", "python"))
from wmr_tools import CAN_RAW_FRAME, pack_can_frame as frame, unpack_can_frame as unpack  # noqa: E402

TIMEOUT_S = 20.0


def expect(rx, want_id, want_data, what):
    try:
        got_id, got_data = unpack(rx.recv(CAN_RAW_FRAME.size))
    except socket.timeout:
        sys.exit(f"FAILED: {what}: no frame within {TIMEOUT_S} s (wanted id 0x{want_id:X} {want_data.hex()})")
    if (got_id, got_data) != (want_id, want_data):
        sys.exit(f"FAILED: {what}: got id 0x{got_id:X} data {got_data.hex()}, wanted id 0x{want_id:X} {want_data.hex()}")
    print(f"ok: {what}: id 0x{got_id & socket.CAN_EFF_MASK:X} data {got_data.hex()}")


def main():
    iface = sys.argv[1]
    rx = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    rx.bind((iface,))
    eff = 0x1ABCDEF0 | socket.CAN_EFF_FLAG
    sff_mask = socket.CAN_SFF_MASK | socket.CAN_EFF_FLAG | socket.CAN_RTR_FLAG
    eff_mask = socket.CAN_EFF_MASK | socket.CAN_EFF_FLAG | socket.CAN_RTR_FLAG
    filters = struct.pack("=6I", 0x123, sff_mask, 0x321, sff_mask, eff, eff_mask)
    rx.setsockopt(socket.SOL_CAN_RAW, socket.CAN_RAW_FILTER, filters)
    rx.settimeout(TIMEOUT_S)
    tx = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    tx.bind((iface,))

    ready = os.environ.get("WMR_CAN_READY_FILE")
    if ready:
        open(ready, "w").close()
    expect(rx, 0x123, bytes.fromhex("DEADBEEF"), "frame from cansend")

    tx.send(frame(0x322, b"\x99"))  # filtered out: must never arrive
    tx.send(frame(0x321, bytes(range(1, 9))))
    expect(rx, 0x321, bytes(range(1, 9)), "standard frame from CAN_RAW (0x322 before it filtered out)")
    tx.send(frame(eff, b"\xca\xfe"))
    expect(rx, eff, b"\xca\xfe", "extended frame from CAN_RAW")
    return 0


if __name__ == "__main__":
    sys.exit(main())
