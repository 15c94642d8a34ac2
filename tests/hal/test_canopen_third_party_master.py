#!/usr/bin/env python3
"""A third-party CANopen master (python canopen 2.4.1) against wmr-sim-drives.

Run by tests/vcan/cases/214_canopen_sdo_client.sh on vcan in the guest; the
simulated drives run lock-step, so the plant advances one control period per
SYNC (canopen's SYNC producer here, 10 ms).

    test_canopen_third_party_master.py --iface vcan0 --nodes 1,2 --rated-torque-mnm 10000
                                  [--consumer-ms 500] [--slack-ms 250]

What canopen does, and what is compared (docs/can.md, "Boot", "Master
heartbeat", "The drive does what it was told"):

- NMT with canopen's NmtMaster: reset node (0x81) -> the boot-up 0x700+n
  [00] seen; start (0x01) / enter pre-operational (0x80) -> the heartbeat
  reports 0x05 / 0x7F; the heartbeat period after 0x1017 = 100 ms.
- canopen's SDO client, every object of the boot script and of the
  watchdog: read; where writable write, read back, restore, read back:
  0x1000, 0x1001, 0x1005, 0x1006, 0x1008 (segmented upload), 0x1014,
  0x1016:01, 0x1017, 0x1018:00..04, 0x1400 (with its event timer 0x1400:05)
  /0x1600/0x1800/0x1801/0x1A00/0x1A01, 0x6007, 0x6060 -> 0x6061, 0x6076, 0x60C2:01/02, 0x6502; the abort
  codes of a missing object (0x06020000), a missing subindex (0x06090011),
  a read-only object (0x06010002) and a wrong size (0x06070010).
- the PDO configuration: canopen's PdoMap.read() of the drive's defaults,
  then PdoMap.save() of the master's mapping (RPDO1 0x6040 + 0x6071, TPDO1
  0x6041 + 0x6064, TPDO2 0x606C, all transmission type 1), then a fresh
  BaseNode402.setup_402_state_machine() reads it back (tpdo.read(),
  rpdo.read()) and it is compared entry by entry.
- canopen's CiA 402 profile (BaseNode402): op_mode (needs 0x6502), the
  state machine to OPERATION ENABLED by RPDO1/TPDO1 on SYNC, statusword bit
  12 in CST, a small torque moves the wheel (TPDO position and velocity).
- the master heartbeat: a canopen LocalNode (node 127) is the heartbeat
  producer (10 ms); 0x1016:01 = 127 << 16 | consumer time; stopping it must
  (and its RPDO: the master dies; SYNC goes on as a bus observer's)
  give, per drive, EMCY 0x8130 (canopen's EMCY consumer) no earlier than the
  consumer time after the last heartbeat and at most --slack-ms later, and
  the 0x6007 reaction (node 1: 3 quick stop -> Quick stop active; node 2:
  1 fault -> Fault); the heartbeat back gives EMCY 0x0000 from the
  quick-stopped drive; a fault reset (controlword 0x80, rising edge) EMCY
  0x0000 from the faulted one.

Each check prints one line (PASS/FAIL, what was compared); all checks run,
and the script exits 1 if any failed. Times are the kernel receive stamps
of the frames (python-can's SocketCAN timestamps).
"""
import argparse
import struct
import sys
import threading
import time

import canopen
from canopen.profiles.p402 import BaseNode402
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

sys.path.insert(0, __import__("os").path.dirname(__file__))
import canopen_od  # noqa: E402

MASTER_ID = 127
SYNC_PERIOD = 0.010
HB_PERIOD_MS = 10


class Checks:
    def __init__(self):
        self.failed = []
        self.passed = 0

    def check(self, ok, what):
        print(("PASS " if ok else "FAIL ") + what, flush=True)
        if ok:
            self.passed += 1
        else:
            self.failed.append(what)
        return ok


class Recorder:
    """Every frame of the given ids with its kernel receive stamp."""

    def __init__(self, network, ids):
        self.lock = threading.Lock()
        self.frames = []
        for i in ids:
            network.subscribe(i, self._on)

    def _on(self, can_id, data, timestamp):
        with self.lock:
            self.frames.append((timestamp, can_id, bytes(data)))

    def since(self, t0, can_id):
        with self.lock:
            return [(t, d) for t, i, d in self.frames if i == can_id and t >= t0]

    def wait(self, t0, can_id, pred, timeout):
        end = time.time() + timeout
        while time.time() < end:
            for t, d in self.since(t0, can_id):
                if pred(d):
                    return t, d
            time.sleep(0.005)
        return None


def hexs(b):
    return b.hex(" ") if b is not None else "-"


def sdo_read(node, index, sub):
    try:
        return node.sdo.upload(index, sub), None
    except SdoAbortedError as e:
        return None, e.code
    except SdoCommunicationError as e:
        return None, str(e)


def check_read(c, node, index, sub, expect=None, what="", fmt="<I"):
    data, err = sdo_read(node, index, sub)
    if err is not None:
        c.check(False, f"node {node.id}: read 0x{index:04X}:{sub:02X} {what}: got abort/error "
                f"{err if isinstance(err, str) else f'0x{err:08X}'}, expected a value")
        return None
    size = struct.calcsize(fmt)
    if len(data) != size:
        c.check(False, f"node {node.id}: read 0x{index:04X}:{sub:02X} {what}: {len(data)} bytes "
                f"({hexs(data)}), expected {size}")
        return None
    v = struct.unpack(fmt, data)[0]
    if expect is None:
        c.check(True, f"node {node.id}: read 0x{index:04X}:{sub:02X} {what} = 0x{v & 0xFFFFFFFF:X} ({v})")
    elif callable(expect):
        c.check(expect(v), f"node {node.id}: read 0x{index:04X}:{sub:02X} {what} = 0x{v & 0xFFFFFFFF:X} ({v})")
    else:
        c.check(v == expect, f"node {node.id}: read 0x{index:04X}:{sub:02X} {what} = {v} (0x{v & 0xFFFFFFFF:X}), "
                f"expected {expect} (0x{expect & 0xFFFFFFFF:X})")
    return v


def write(c, node, index, sub, value, fmt, what):
    try:
        node.sdo.download(index, sub, struct.pack(fmt, value))
        return True
    except (SdoAbortedError, SdoCommunicationError) as e:
        code = f"abort 0x{e.code:08X}" if isinstance(e, SdoAbortedError) else str(e)
        c.check(False, f"node {node.id}: write 0x{index:04X}:{sub:02X} {what} = {value}: {code}")
        return False


def write_read_restore(c, node, index, sub, value, fmt, what, then=None):
    """Write VALUE, read it back (and THEN(node) if given), restore the old value, read it back."""
    old = check_read(c, node, index, sub, None, what + " (before)", fmt)
    if old is None:
        return
    if write(c, node, index, sub, value, fmt, what):
        check_read(c, node, index, sub, value, what + " after writing it", fmt)
        if then is not None:
            then(node)
    if write(c, node, index, sub, old, fmt, what + " (restore)"):
        check_read(c, node, index, sub, old, what + " restored", fmt)


def write_same(c, node, index, value, what):
    """CiA 301 lets 0x1005 / 0x1014 be rw or const: a write of the value it has is acknowledged
    (then it reads back) or refused as read-only (0x06010002); anything else fails."""
    try:
        node.sdo.download(index, 0, struct.pack("<I", value))
    except SdoAbortedError as e:
        c.check(e.code == 0x06010002, f"node {node.id}: write of its own value 0x{value:X} to 0x{index:04X}:00 {what}: "
                f"abort 0x{e.code:08X} (0x06010002 read-only, or an acknowledge, expected)")
        return
    except SdoCommunicationError as e:
        c.check(False, f"node {node.id}: write of 0x{value:X} to 0x{index:04X}:00 {what}: {e}")
        return
    check_read(c, node, index, 0, value, what + " after writing its own value (acknowledged)")


def check_abort(c, node, what, expect, fn):
    try:
        fn()
        c.check(False, f"node {node.id}: {what}: no abort, expected 0x{expect:08X}")
    except SdoAbortedError as e:
        c.check(e.code == expect, f"node {node.id}: {what}: abort 0x{e.code:08X}, expected 0x{expect:08X}")
    except SdoCommunicationError as e:
        c.check(False, f"node {node.id}: {what}: {e}, expected abort 0x{expect:08X}")


def nmt_checks(c, net, rec, nodes):
    for n, node in nodes.items():
        t0 = time.time()
        node.nmt.send_command(0x81)
        got = rec.wait(t0 - 0.001, 0x700 + n, lambda d: d == b"\x00", 2.0)
        if c.check(got is not None, f"node {n}: NMT reset node (000#81{n:02X}) -> boot-up 0x{0x700 + n:03X} [00]"
                   + (f" after {(got[0] - t0) * 1e3:.1f} ms (limit 2000 ms)" if got else " not seen in 2 s")):
            c.check(node.nmt.state == "PRE-OPERATIONAL",
                    f"node {n}: canopen's NMT state after the boot-up is {node.nmt.state}, expected PRE-OPERATIONAL")
    for n, node in nodes.items():
        write_read_restore(c, node, 0x1017, 0, 100, "<H", "producer heartbeat time [ms]",
                           then=lambda nd: heartbeat_period(c, rec, nd, 100))
        write(c, node, 0x1017, 0, 100, "<H", "producer heartbeat time [ms]")
        for cmd, state, code in (("OPERATIONAL", 0x05, 0x01), ("PRE-OPERATIONAL", 0x7F, 0x80)):
            t0 = time.time()
            node.nmt.state = cmd
            got = rec.wait(t0, 0x700 + n, lambda d, s=state: d == bytes([s]), 1.0)
            c.check(got is not None, f"node {n}: NMT 000#{code:02X}{n:02X} ({cmd}) -> heartbeat [{state:02X}]"
                    + (f" after {(got[0] - t0) * 1e3:.1f} ms" if got else " not seen in 1 s"))


def heartbeat_period(c, rec, node, ms):
    t0 = time.time()
    time.sleep(1.3)
    ts = [t for t, _ in rec.since(t0, 0x700 + node.id)]
    gaps = sorted((b - a) * 1e3 for a, b in zip(ts, ts[1:]))
    if not c.check(len(gaps) >= 8, f"node {node.id}: {len(ts)} heartbeats in 1.3 s at 0x1017 = {ms} ms (>= 9 expected)"):
        return
    med = gaps[len(gaps) // 2]
    c.check(abs(med - ms) <= 10, f"node {node.id}: heartbeat period median {med:.1f} ms (min {gaps[0]:.1f}, max "
            f"{gaps[-1]:.1f}), expected {ms} +- 10 ms")


def object_checks(c, rec, nodes, rated_mnm):
    for n, node in nodes.items():
        check_read(c, node, 0x1000, 0, lambda v: v & 0xFFFF == 402, "device type (low word 402)")
        check_read(c, node, 0x1001, 0, None, "error register", "<B")
        sub0 = check_read(c, node, 0x1018, 0, lambda v: 1 <= v <= 4, "identity: highest subindex 1..4", "<B")
        for s in range(1, (sub0 or 0) + 1):
            check_read(c, node, 0x1018, s, None, "identity")
        check_read(c, node, 0x1005, 0, lambda v: v & 0x400007FF == 0x80, "COB-ID SYNC: consumer (bit 30 clear) of 0x080")
        check_read(c, node, 0x1014, 0, 0x80 + n, "COB-ID EMCY: valid, 0x080 + node")
        for index, value, what in ((0x1005, 0x80, "COB-ID SYNC"), (0x1014, 0x80 + n, "COB-ID EMCY")):
            write_same(c, node, index, value, what)
        check_read(c, node, 0x6076, 0, rated_mnm, "motor rated torque [mN m]")
        check_read(c, node, 0x6502, 0, lambda v: v & canopen_od.SUPPORTED_MODES == canopen_od.SUPPORTED_MODES,
                   "supported drive modes: bit 3 (pt) and bit 9 (cst) set")
        device_name(c, rec, node)
        write_read_restore(c, node, 0x1016, 1, (MASTER_ID << 16) | 1234, "<I", "consumer heartbeat time")
        write_read_restore(c, node, 0x6007, 0, 1, "<h", "abort connection option code")
        write_read_restore(c, node, 0x60C2, 1, 2, "<B", "interpolation time period value")
        write_read_restore(c, node, 0x60C2, 2, -4, "<b", "interpolation time index")
        write_read_restore(c, node, 0x1006, 0, 2000, "<I", "communication cycle period [us]")
        check_read(c, node, 0x1400, 0, 5, "RPDO1 communication: highest subindex 5 (the event timer)", "<B")
        write_read_restore(c, node, 0x1400, 5, 250, "<H", "RPDO1 event timer (deadline) [ms]")
        for mode in (10, 4):
            if write(c, node, 0x6060, 0, mode, "<b", "modes of operation"):
                check_read(c, node, 0x6060, 0, mode, "modes of operation", "<b")
                check_read(c, node, 0x6061, 0, mode, "modes of operation display after 0x6060 = %d" % mode, "<b")
        write(c, node, 0x6060, 0, 10, "<b", "modes of operation (cst)")
        check_abort(c, node, "read of the missing object 0x2000:00", 0x06020000, lambda: node.sdo.upload(0x2000, 0))
        check_abort(c, node, "read of the missing subindex 0x1018:10", 0x06090011, lambda: node.sdo.upload(0x1018, 0x10))
        check_abort(c, node, "write of the read-only 0x1000:00", 0x06010002,
                    lambda: node.sdo.download(0x1000, 0, struct.pack("<I", 0x00020192)))
        check_abort(c, node, "write of 4 bytes to the u16 0x6007:00", 0x06070010,
                    lambda: node.sdo.download(0x6007, 0, struct.pack("<I", 3)))
        check_abort(c, node, "write of 1 byte to the u32 0x1006:00", 0x06070010,
                    lambda: node.sdo.download(0x1006, 0, b"\x01"))


def device_name(c, rec, node):
    """0x1008 by canopen's upload; the server's replies show whether it was segmented."""
    t0 = time.time()
    data, err = sdo_read(node, 0x1008, 0)
    replies = [d for _, d in rec.since(t0 - 0.001, 0x580 + node.id)]
    first = replies[0][0] if replies else None
    desc = f"replies {' | '.join(hexs(d) for d in replies[:6])}"
    if err is not None:
        c.check(False, f"node {node.id}: read 0x1008:00 device name: abort/error "
                f"{err if isinstance(err, str) else f'0x{err:08X}'}, expected a segmented upload ({desc})")
        return
    text = data.decode("latin-1")
    segmented = first is not None and first & 0xE2 == 0x40 and len(replies) >= 2
    c.check(len(data) > 4 and segmented,
            f"node {node.id}: read 0x1008:00 device name '{text}' ({len(data)} bytes) by segmented upload: "
            f"initiate reply command 0x{first or 0:02X} (0x41 expected, e bit clear), {len(replies) - 1} segments")


def expected_maps(n):
    return {
        "rpdo": {1: (0x200 + n, [(0x6040, 0, 16), (0x6071, 0, 16)])},
        "tpdo": {1: (0x180 + n, [(0x6041, 0, 16), (0x6064, 0, 32)]), 2: (0x280 + n, [(0x606C, 0, 32)])},
    }


def pdo_checks(c, nodes, net, rated_mnm):
    """Defaults read by canopen, then the master's mapping saved by canopen and read back by a fresh node."""
    fresh = {}
    for n, node in nodes.items():
        try:
            node.tpdo.read()
            node.rpdo.read()
            desc = "; ".join(f"{kind}{k} 0x{m.cob_id:03X} {'valid' if m.enabled else 'invalid'} type {m.trans_type} "
                             f"[{', '.join(f'0x{v.index:04X}:{v.subindex:02X}/{v.length}' for v in m.map)}]"
                             for kind, maps in (("RPDO", node.rpdo), ("TPDO", node.tpdo)) for k, m in maps.map.items())
            c.check(True, f"node {n}: PDO defaults read by canopen: {desc}")
        except (SdoAbortedError, SdoCommunicationError, KeyError) as e:
            c.check(False, f"node {n}: canopen tpdo.read()/rpdo.read() of the defaults failed: {e!r}")
        for kind, maps in expected_maps(n).items():
            for k, (cob, entries) in maps.items():
                m = getattr(node, kind)[k]
                m.clear()
                for idx, sub, _ in entries:
                    m.add_variable(idx, sub)
                m.cob_id = cob
                m.trans_type = 1
                m.enabled = True
                try:
                    m.save()
                    c.check(True, f"node {n}: canopen PdoMap.save() of {kind.upper()}{k} (invalidate, type 1, "
                            f"sub0 = 0, entries, sub0 = {len(entries)}, validate) accepted")
                except (SdoAbortedError, SdoCommunicationError) as e:
                    c.check(False, f"node {n}: canopen PdoMap.save() of {kind.upper()}{k}: {e}")
        del net[n]  # the node that configured the PDOs; a fresh one reads them from the drive
        f = BaseNode402(n, canopen_od.build(n, rated_mnm))
        net.add_node(f)
        try:
            f.nmt.wait_for_heartbeat(2.0)  # its NMT state, which setup_402_state_machine() asserts
            f.setup_402_state_machine(read_pdos=True)
        except (SdoAbortedError, SdoCommunicationError, KeyError, AssertionError, canopen.nmt.NmtError) as e:
            c.check(False, f"node {n}: BaseNode402.setup_402_state_machine(read_pdos=True) in NMT state "
                    f"{f.nmt.state}: {type(e).__name__} {e}")
        for kind, maps in expected_maps(n).items():
            for k, (cob, entries) in maps.items():
                m = getattr(f, kind)[k]
                got = [(v.index, v.subindex, v.length) for v in m.map]
                c.check(m.cob_id == cob and m.enabled and m.trans_type == 1 and got == entries,
                        f"node {n}: {kind}.read() of {kind.upper()}{k}: COB-ID 0x{m.cob_id or 0:03X} "
                        f"{'valid' if m.enabled else 'invalid'} type {m.trans_type} {fmt_map(got)}; "
                        f"expected 0x{cob:03X} valid type 1 {fmt_map(entries)}")
        fresh[n] = f
    return fresh


def fmt_map(entries):
    return "[" + ", ".join(f"0x{i:04X}:{s:02X}/{b}" for i, s, b in entries) + "]"


def enable_checks(c, net, nodes, rec):
    """BaseNode402: mode, the state machine to OPERATION ENABLED, bit 12 in CST, a torque moves the wheel."""
    for n, node in nodes.items():
        try:
            node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
            c.check(node.op_mode == "CYCLIC SYNCHRONOUS TORQUE",
                    f"node {n}: BaseNode402.op_mode = CST (checks 0x6502, writes 0x6060, reads 0x6061): "
                    f"reads {node.op_mode}")
        except (SdoAbortedError, SdoCommunicationError, TypeError, KeyError) as e:
            c.check(False, f"node {n}: BaseNode402.op_mode = 'CYCLIC SYNCHRONOUS TORQUE' (reads 0x6502 first) "
                    f"raised {type(e).__name__}: {e}")
        node.nmt.state = "OPERATIONAL"
    for node in nodes.values():
        if node.rpdo[1].enabled and len(node.rpdo[1].map) == 2:
            node.rpdo[1]["Controlword"].raw = 0
            node.rpdo[1]["Target torque"].raw = 0
            node.rpdo[1].start(SYNC_PERIOD)
    ok = {}
    for n, node in nodes.items():
        t0 = time.time()
        if 0x6040 not in node.rpdo_pointers or 0x6041 not in node.tpdo_pointers:
            ok[n] = False
            c.check(False, f"node {n}: BaseNode402 found no controlword in an RPDO / statusword in a TPDO: not enabled")
            continue
        try:
            node.state = "OPERATION ENABLED"
            ok[n] = True
        except (RuntimeError, ValueError) as e:
            ok[n] = False
            c.check(False, f"node {n}: BaseNode402.state = 'OPERATION ENABLED': {e} (statusword "
                    f"0x{node.statusword:04X}, state {node.state})")
            continue
        node.check_statusword(1.0)
        sw = node.statusword
        c.check(node.state == "OPERATION ENABLED" and sw & 0x1000 != 0,
                f"node {n}: BaseNode402 state OPERATION ENABLED after {(time.time() - t0) * 1e3:.0f} ms, statusword "
                f"0x{sw:04X} (bit 12 set: follows the target in CST)")
    for n, node in nodes.items():
        if not ok.get(n):
            continue
        node.check_statusword(1.0)
        p0 = node.tpdo_values.get(0x6064, 0)
        node.rpdo[1]["Target torque"].raw = 50  # per mille of 0x6076
        time.sleep(0.4)
        node.check_statusword(1.0)
        p1, v1 = node.tpdo_values.get(0x6064, 0), node.tpdo_values.get(0x606C, 0)
        node.rpdo[1]["Target torque"].raw = 0
        c.check(p1 > p0 and v1 > 0, f"node {n}: target torque 50 per mille for 0.4 s by RPDO1: TPDO1 position "
                f"{p0} -> {p1} counts, TPDO2 velocity {v1} counts/s (both increase)")
    return ok


def heartbeat_checks(c, net, nodes, rec, consumer_ms, slack_ms, producer):
    """Stop the producer: 0x8130 and the 0x6007 reaction; restart: 0x0000; fault reset: 0x0000."""
    reactions = {1: (3, "QUICK STOP ACTIVE"), 2: (1, "FAULT")}
    for n, node in nodes.items():
        write(c, node, 0x6007, 0, reactions[n][0], "<h", "abort connection option code")
        check_read(c, node, 0x6007, 0, reactions[n][0], "abort connection option code", "<h")
    for node in nodes.values():
        node.emcy.reset()
    # the master dies: its heartbeat and its RPDO stop together; the SYNC goes on (a bus observer's,
    # as in case 211) so that the TPDOs show the drives' state
    producer.nmt.stop_heartbeat()
    for node in nodes.values():
        node.rpdo[1].stop()
    t_stop = time.time()
    time.sleep(0.05)
    hb = rec.since(t_stop - 1.0, 0x700 + MASTER_ID)
    last_hb = hb[-1][0] if hb else t_stop
    c.check(bool(hb), f"master heartbeat 0x{0x700 + MASTER_ID:03X} stopped; its last frame "
            f"{(t_stop - last_hb) * 1e3:.1f} ms before the stop call")
    deadline = time.time() + (consumer_ms + slack_ms) / 1e3 + 1.0
    for n, node in nodes.items():
        opt, state = reactions[n]
        got = None
        while time.time() < deadline and got is None:
            got = next((e for e in node.emcy.log if e.code == 0x8130), None)
            time.sleep(0.01)
        if got is None:
            c.check(False, f"node {n}: no EMCY 0x8130 within {consumer_ms + slack_ms} ms + 1 s of the last heartbeat "
                    f"(canopen's EMCY log: {[hex(e.code) for e in node.emcy.log]})")
            continue
        d = (got.timestamp - last_hb) * 1e3
        c.check(consumer_ms - 1 <= d <= consumer_ms + slack_ms and got.register & 0x11 == 0x11,
                f"node {n}: canopen EMCY consumer: 0x{got.code:04X} register 0x{got.register:02X} {d:.1f} ms after "
                f"the last heartbeat (bound [{consumer_ms - 1}, {consumer_ms + slack_ms}] ms, register bits 0 and 4)")
        node.check_statusword(1.0)
        node.check_statusword(1.0)
        c.check(node.state == state, f"node {n}: 0x6007 = {opt}: state {node.state} (statusword "
                f"0x{node.statusword:04X}), expected {state}")
    for node in nodes.values():
        node.emcy.reset()
    t0 = time.time()
    producer.nmt.start_heartbeat(HB_PERIOD_MS)
    for node in nodes.values():  # the master is back: controlword 0x00 (disable voltage) first
        node.rpdo[1]["Controlword"].raw = 0x00
        node.rpdo[1]["Target torque"].raw = 0
        node.rpdo[1].start(SYNC_PERIOD)
    got = rec.wait(t0, 0x81, lambda d: d[:2] == b"\x00\x00", 2.0)
    c.check(got is not None, "node 1 (quick stopped): heartbeat back -> EMCY 0x0000 "
            + (f"after {(got[0] - t0) * 1e3:.1f} ms: {hexs(got[1])}" if got else "not seen in 2 s"))
    f = rec.since(t0, 0x82)
    c.check(not any(d[:2] == b"\x00\x00" for _, d in f), f"node 2 (Fault): heartbeat back -> no EMCY 0x0000 while "
            f"in Fault ({len(f)} EMCY)")
    node = nodes[2]
    t0 = time.time()
    node.controlword = 0x00
    time.sleep(0.1)
    node.controlword = 0x80  # fault reset, rising edge
    got = rec.wait(t0, 0x82, lambda d: d[:2] == b"\x00\x00", 2.0)
    c.check(got is not None, "node 2: fault reset (controlword 0x00 -> 0x80 by RPDO1) -> EMCY 0x0000 "
            + (f"after {(got[0] - t0) * 1e3:.1f} ms: {hexs(got[1])}" if got else "not seen in 2 s"))
    c.check(any(e.code == 0 for e in node.emcy.log), "node 2: canopen's EMCY consumer logged the error reset 0x0000 "
            f"(log {[hex(e.code) for e in node.emcy.log]})")
    time.sleep(0.1)
    node.controlword = 0x00
    node.check_statusword(1.0)
    node.check_statusword(1.0)
    c.check(node.state == "SWITCH ON DISABLED", f"node 2: after the fault reset state {node.state} "
            f"(statusword 0x{node.statusword:04X}), expected SWITCH ON DISABLED")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--iface", default="vcan0")
    ap.add_argument("--nodes", default="1,2")
    ap.add_argument("--rated-torque-mnm", type=int, default=10000)
    ap.add_argument("--consumer-ms", type=int, default=500)
    ap.add_argument("--slack-ms", type=int, default=250,
                    help="bound on the drive's reaction after the consumer time (the guest's emulation)")
    ap.add_argument("--state-timeout-s", type=float, default=5.0,
                    help="BaseNode402 state change timeouts (canopen's default 0.8 s; the guest is slow)")
    a = ap.parse_args()
    ids = [int(x) for x in a.nodes.split(",")]
    if ids != [1, 2]:
        print("the reactions are assigned to nodes 1 and 2", file=sys.stderr)
        return 2
    c = Checks()
    t_start = time.time()
    net = canopen.Network()
    net.connect(interface="socketcan", channel=a.iface)
    watch = [0x700 + n for n in ids] + [0x580 + n for n in ids] + [0x80 + n for n in ids] + [0x700 + MASTER_ID]
    rec = Recorder(net, watch)
    nodes = {}
    for n in ids:
        nodes[n] = BaseNode402(n, canopen_od.build(n, a.rated_torque_mnm))
        net.add_node(nodes[n])
    try:
        nmt_checks(c, net, rec, nodes)
        object_checks(c, rec, nodes, a.rated_torque_mnm)
        fresh = pdo_checks(c, nodes, net, a.rated_torque_mnm)
        for f in fresh.values():
            f.TIMEOUT_SWITCH_STATE_FINAL = a.state_timeout_s
            f.TIMEOUT_SWITCH_STATE_SINGLE = a.state_timeout_s / 2
            f.TIMEOUT_CHECK_TPDO = 1.0
        producer = canopen.LocalNode(MASTER_ID, canopen.ObjectDictionary())
        net.add_node(producer)
        producer.nmt.state = "OPERATIONAL"
        producer.nmt.start_heartbeat(HB_PERIOD_MS)
        for n, f in fresh.items():
            write(c, f, 0x1016, 1, (MASTER_ID << 16) | a.consumer_ms, "<I", "consumer heartbeat time")
            check_read(c, f, 0x1016, 1, (MASTER_ID << 16) | a.consumer_ms, "consumer heartbeat time (watchdog)")
        net.sync.start(SYNC_PERIOD)
        ok = enable_checks(c, net, fresh, rec)
        if all(ok.get(n) for n in ids):
            heartbeat_checks(c, net, fresh, rec, a.consumer_ms, a.slack_ms, producer)
        else:
            c.check(False, "heartbeat-loss checks not run: the drives were not enabled by BaseNode402")
        for f in fresh.values():  # the watchdog back at its reset values before the producer stops
            for index, sub, value, fmt, what in ((0x1016, 1, 0, "<I", "consumer heartbeat time (restore)"),
                                                 (0x6007, 0, 2, "<h", "abort connection option code (restore)")):
                if write(c, f, index, sub, value, fmt, what):
                    check_read(c, f, index, sub, value, what, fmt)
        net.sync.stop()
        for f in fresh.values():
            if f.rpdo[1].enabled:
                f.rpdo[1].stop()
            f.nmt.state = "PRE-OPERATIONAL"
        producer.nmt.stop_heartbeat()
    finally:
        net.disconnect()
    print(f"figures: {c.passed} checks passed, {len(c.failed)} failed, {time.time() - t_start:.1f} s")
    for f in c.failed:
        print("FAILED: " + f)
    return 1 if c.failed else 0


if __name__ == "__main__":
    sys.exit(main())
