#!/usr/bin/env python3
"""A stand-in service for wmr-cmd's end-to-end test (tests/svc), written
independently of the C library: the canonical encoding of docs/service.md
with struct, HMAC-SHA256 with the standard library's hmac/hashlib, LCM's
Python module (.venv) and the generated types (--types).

    responder.py serve --types DIR --key FILE --log FILE [--mode M] [--reject KIND=REASON ...]
    responder.py publish --types DIR --hex HEX [--pose X,Y,THETA]

serve: verifies every command_t on WMR_CMD (MAC, then seq > the last
accepted, then the plan's CRC for RUN_PLAN), answers an ack_t on WMR_ACK
(--mode answer), nothing (silent) or an ack of another seq (wrong-seq), publishes a
service_status_t on WMR_SERVICE every 0.1 s, and writes one JSON line per
command to --log: seq, kind, verdict, reason, the message's LCM bytes (hex).
It prints "ready" once subscribed. publish: one command_t from LCM bytes
(a captured one), with its pose changed by --pose (the MAC left as it was).
"""
import argparse
import hashlib
import hmac
import json
import os
import struct
import sys
import time
import zlib

import lcm

CHANNEL_CMD, CHANNEL_ACK, CHANNEL_SERVICE = "WMR_CMD", "WMR_ACK", "WMR_SERVICE"
TAG = b"WMRCMD1"


def canonical(msg):
    """docs/service.md: tag, seq, kind, pose, len(path) + path, plan_crc; big-endian."""
    path = msg.plan_path.encode("utf-8")
    return (TAG + struct.pack(">qb3dI", msg.seq, msg.kind, *msg.pose, len(path)) + path
            + struct.pack(">q", msg.plan_crc))


def plan_crc(path):
    """The plan's CRC-32: that of every byte before its last four (docs/plan-format.md)."""
    with open(path, "rb") as f:
        data = f.read()
    return zlib.crc32(data[:-4]) if len(data) > 4 else -1


class Service:
    def __init__(self, a, types):
        self.a, self.t = a, types
        with open(a.key, "rb") as f:
            self.key = f.read()
        assert len(self.key) == 32, "%s: %d bytes" % (a.key, len(self.key))
        self.reject = dict(r.split("=", 1) for r in a.reject)
        self.last_seq = 0
        self.cycle = 0
        self.status = types.service_status_t()
        self.status.plan, self.status.last_reason = "", ""
        self.log = open(a.log, "a")
        self.lc = lcm.LCM(a.lcm_url)

    def verdict(self, msg):
        """(accepted, reason, counter) - the checks in the service's order."""
        mac = hmac.new(self.key, canonical(msg), hashlib.sha256).digest()
        if not hmac.compare_digest(mac, bytes(msg.mac)):
            return False, "mac mismatch", "rejected_mac"
        if msg.seq <= self.last_seq:
            return False, "replay: seq %d <= last accepted %d" % (msg.seq, self.last_seq), "rejected_replay"
        name = KINDS.get(msg.kind, "")
        if name in self.reject:
            return False, self.reject[name], "rejected_invalid"
        if msg.kind == self.t.command_t.RUN_PLAN:
            crc = plan_crc(msg.plan_path) if os.path.isfile(msg.plan_path) else -1
            if crc != msg.plan_crc:
                return False, "plan crc mismatch: %s has 0x%08x, command 0x%08x" % (
                    msg.plan_path, crc & 0xffffffff, msg.plan_crc), "rejected_invalid"
        return True, "", None

    def on_cmd(self, channel, data):
        t_rx = int(time.time() * 1e6)
        msg = self.t.command_t.decode(data)
        accepted, reason, counter = self.verdict(msg)
        if accepted:
            self.last_seq = msg.seq
            self.cycle += 1000
        else:
            setattr(self.status, counter, getattr(self.status, counter) + 1)
        s = self.status
        s.last_seq, s.last_kind, s.last_accepted, s.last_reason = msg.seq, msg.kind, accepted, reason
        self.log.write(json.dumps({"seq": msg.seq, "kind": msg.kind, "accepted": accepted, "reason": reason,
                                   "plan_path": msg.plan_path, "plan_crc": msg.plan_crc,
                                   "lcm_hex": data.hex()}) + "\n")
        self.log.flush()
        self.answer(msg, accepted, reason, t_rx)

    def answer(self, msg, accepted, reason, t_rx):
        if self.a.mode == "silent":
            return
        ack = self.t.ack_t()
        ack.seq = msg.seq + (1 if self.a.mode == "wrong-seq" else 0)
        ack.kind, ack.accepted, ack.reason = msg.kind, accepted, reason
        ack.utime_received, ack.utime_acked = t_rx, int(time.time() * 1e6)
        ack.cycle = self.cycle if accepted else 0
        self.lc.publish(CHANNEL_ACK, ack.encode())

    def serve(self):
        self.lc.subscribe(CHANNEL_CMD, self.on_cmd)
        print("ready", flush=True)
        next_status = time.monotonic()
        while True:
            self.lc.handle_timeout(50)
            if time.monotonic() >= next_status:
                self.status.utime = int(time.time() * 1e6)
                self.lc.publish(CHANNEL_SERVICE, self.status.encode())
                next_status += 0.1


KINDS = {1: "goal", 2: "run", 3: "pause", 4: "resume", 5: "stop", 6: "estop", 7: "reset", 8: "pose"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["serve", "publish"])
    ap.add_argument("--types", required=True, help="generated Python types (build/.../lcmtypes/python)")
    ap.add_argument("--lcm-url", default="udpm://239.255.76.67:7667?ttl=0")
    ap.add_argument("--key", help="serve: the key file (32 raw bytes)")
    ap.add_argument("--log", help="serve: one JSON line per command")
    ap.add_argument("--mode", choices=["answer", "silent", "wrong-seq"], default="answer")
    ap.add_argument("--reject", action="append", default=[], help="serve: KIND=REASON (KIND as wmr-cmd's verb)")
    ap.add_argument("--hex", help="publish: a command_t's LCM bytes")
    ap.add_argument("--pose", help="publish: X,Y,THETA to put in instead (the MAC unchanged)")
    a = ap.parse_args()
    sys.path.insert(0, a.types)
    import wmr  # noqa: E402 (the generated package)
    if a.what == "serve":
        Service(a, wmr).serve()
    msg = wmr.command_t.decode(bytes.fromhex(a.hex))
    if a.pose:
        msg.pose = [float(v) for v in a.pose.split(",")]
    lc = lcm.LCM(a.lcm_url)
    lc.publish(CHANNEL_CMD, msg.encode())
    time.sleep(0.05)


if __name__ == "__main__":
    main()
