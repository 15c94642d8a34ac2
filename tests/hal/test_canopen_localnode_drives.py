"""The judge of vcan case 215: the project's master against python canopen's
LocalNode drives (tests/hal/canopen_localnode_drives.py, the drives program,
whose docstring says what the run can and cannot show), judged from the run's
candump -L log, one test per drive of --nodes and per phase: the boot
script's SDO writes acknowledged in order without abort (docs/can.md, "Boot"),
the boot-up after NMT reset communication before NMT start, heartbeats in
Operational, Operation enabled (0x1237 in CST), the torque commanded by RPDO1
and integrated by the drive, the stop (quick stop, disable voltage, NMT
pre-operational).

    python -m pytest -s test_canopen_localnode_drives.py --localnode-log LOG --nodes 1,2 --torque-permille R,L --mode 10

(options: tests/hal/conftest.py; without --localnode-log every test is
skipped). -s prints each test's figures.
"""
import re

import pytest

LINE = re.compile(r"^\((\d+\.\d+)\)\s+\S+\s+([0-9A-Fa-f]{3})#([0-9A-Fa-f]*)$")
SDO_WRITE_CS = (0x2F, 0x2B, 0x27, 0x23)
CST = (8, 9, 10)


def load(path):
    frames = []
    with open(path, encoding="ascii") as f:
        for raw in f:
            m = LINE.match(raw.strip())
            if m:
                frames.append((float(m.group(1)), int(m.group(2), 16), bytes.fromhex(m.group(3))))
    return frames


def boot_writes(n, mode, cst):
    """(index, sub, value) the master's boot script writes (docs/can.md, "Boot"), in order."""
    w = [(0x6060, 0, mode)]
    if cst:
        w += [(0x60C2, 1, None), (0x60C2, 2, None)]
    w += [(0x1006, 0, None), (0x1017, 0, None),
          (0x1400, 1, 0x80000200 + n), (0x1400, 2, 1), (0x1600, 0, 0), (0x1600, 1, 0x60400010),
          (0x1600, 2, 0x60710010), (0x1600, 0, 2), (0x1400, 1, 0x200 + n),
          (0x1800, 1, 0x80000180 + n), (0x1800, 2, 1), (0x1A00, 0, 0), (0x1A00, 1, 0x60410010),
          (0x1A00, 2, 0x60640020), (0x1A00, 0, 2), (0x1800, 1, 0x180 + n),
          (0x1801, 1, 0x80000280 + n), (0x1801, 2, 1), (0x1A01, 0, 0), (0x1A01, 1, 0x606C0020),
          (0x1A01, 0, 1), (0x1801, 1, 0x280 + n), (0x1016, 1, None), (0x6007, 0, None), (0x1400, 5, None)]
    return w


def check(ok, what):
    """Print the line the case's log keeps, then assert it."""
    print(("PASS " if ok else "FAIL ") + what)
    assert ok, what


@pytest.fixture(scope="session")
def frames(opt):
    path = opt("--localnode-log")
    if not path:
        pytest.skip("no --localnode-log: these tests judge vcan case 215's candump logs")
    f = load(path)
    print(f"judged {len(f)} frames of {path}")
    return f


@pytest.fixture(scope="session")
def torque_of(opt):
    """node id -> the torque per mille commanded (--torque-permille R,L, in the order of --nodes)."""
    tq = [int(x) for x in opt("--torque-permille").split(",") if x]
    ids = [int(x) for x in opt("--nodes").split(",")]
    if len(tq) != len(ids):
        raise pytest.UsageError(f"--torque-permille {opt('--torque-permille')!r}: one per node of --nodes {ids}")
    return dict(zip(ids, tq))


def nmt_of(frames, n):
    return [(t, d[0]) for t, i, d in frames if i == 0 and len(d) == 2 and d[1] in (0, n)]


def heartbeats(frames, n):
    return [(t, d[0]) for t, i, d in frames if i == 0x700 + n and len(d) == 1]


def boot_times(frames, n):
    """(NMT reset communication, the boot-up after it, NMT start), each None when missing."""
    nmt, hb = nmt_of(frames, n), heartbeats(frames, n)
    t_reset = next((t for t, c in nmt if c == 0x82), None)
    t_start = next((t for t, c in nmt if c == 0x01), None)
    t_boot = next((t for t, s in hb if t_reset is not None and t > t_reset and s == 0), None)
    return t_reset, t_boot, t_start


def tpdo1(frames, n):
    return [(t, int.from_bytes(d[0:2], "little"), int.from_bytes(d[2:6], "little", signed=True))
            for t, i, d in frames if i == 0x180 + n and len(d) == 6]


def enabled(frames, n):
    return [x for x in tpdo1(frames, n) if x[1] & 0x6F == 0x27]


def rpdo1(frames, n):
    return [(t, int.from_bytes(d[0:2], "little"), int.from_bytes(d[2:4], "little", signed=True))
            for t, i, d in frames if i == 0x200 + n and len(d) == 4]


def changes(values):
    out = []
    for v in values:
        if not out or out[-1] != v:
            out.append(v)
    return out


def test_boot_script_acknowledged(frames, opt, n):
    sdo = [(t, i, d) for t, i, d in frames if i in (0x600 + n, 0x580 + n)]
    writes, aborts, unanswered = [], [], 0
    for k, (t, i, d) in enumerate(sdo):
        if i != 0x600 + n:
            continue
        reply = next(((t2, d2) for t2, i2, d2 in sdo[k + 1:k + 4] if i2 == 0x580 + n and d2[1:4] == d[1:4]), None)
        index, sub = d[1] | d[2] << 8, d[3]
        if reply is None:
            unanswered += 1
        elif reply[1][0] == 0x80:
            aborts.append(f"0x{index:04X}:{sub:02X} abort 0x{int.from_bytes(reply[1][4:8], 'little'):08X}")
        elif d[0] in SDO_WRITE_CS and reply[1][0] == 0x60:
            size = 4 - ((d[0] >> 2) & 3)
            writes.append((index, sub, int.from_bytes(d[4:4 + size], "little")))
    mode = opt("--mode")
    want = boot_writes(n, mode, mode in CST)
    it = iter(writes)
    missing = [w for w in want if not any(w[:2] == x[:2] and (w[2] is None or w[2] == x[2]) for x in it)]
    check(not missing and not aborts,
          f"node {n}: {len(writes)} SDO writes acknowledged (0x60), the boot script's {len(want)} in order"
          + (f"; missing/out of order: {[f'0x{a:04X}:{b:02X}' for a, b, _ in missing]}" if missing else "")
          + (f"; aborts: {aborts}" if aborts else "; no abort")
          + f"; {unanswered} request(s) not answered (a retry or one given up for a 0x00 heartbeat)")


def test_boot_up_before_start(frames, n):
    t_reset, t_boot, t_start = boot_times(frames, n)
    check(t_reset is not None and t_boot is not None and t_start is not None and t_boot < t_start,
          f"node {n}: NMT 0x82 -> boot-up 0x{0x700 + n:03X} [00]"
          + (f" {(t_boot - t_reset) * 1e3:.1f} ms later" if t_boot and t_reset else " missing")
          + " -> NMT 0x01 start" + ("" if t_start else " missing"))


def test_heartbeat_operational(frames, n):
    _, t_boot, t_start = boot_times(frames, n)
    hb = heartbeats(frames, n)
    zeros = sum(1 for t, s in hb if t_boot and t_start and t_boot < t < t_start and s == 0)
    ops = sum(1 for t, s in hb if t_start and t > t_start and s == 0x05)
    check(ops >= 1, f"node {n}: {zeros} heartbeat(s) with state 0x00 (LocalNode, not started) during the boot, "
          f"{ops} with 0x05 after NMT start")


def test_operation_enabled(frames, opt, n):
    oe = enabled(frames, n)
    want_sw = 0x1237 if opt("--mode") in CST else 0x0237
    check(bool(oe) and all(x[1] == want_sw for x in oe),
          f"node {n}: {len(oe)} TPDO1 in Operation enabled, statusword(s) {sorted({hex(x[1]) for x in oe})} "
          f"(expected {want_sw:#06x}: bit 12 set in CST)")


def test_torque_commanded(frames, torque_of, n):
    driven = [x for x in rpdo1(frames, n) if x[1] == 0x0F and x[2] == torque_of[n]]
    check(len(driven) >= 100, f"node {n}: {len(driven)} RPDO1 with controlword 0x0F and torque {torque_of[n]} "
          f"per mille (>= 100 expected)")


def test_torque_integrated(frames, n):
    oe = enabled(frames, n)
    tp2 = [int.from_bytes(d[0:4], "little", signed=True) for t, i, d in frames if i == 0x280 + n and len(d) == 4]
    check(bool(oe and tp2), f"node {n}: " + ("TPDO1 in Operation enabled and TPDO2 seen" if oe and tp2 else
                                             "no TPDO1 in Operation enabled or no TPDO2"))
    check(oe[-1][2] > oe[0][2] and max(tp2) > 0,
          f"node {n}: position {oe[0][2]} -> {oe[-1][2]} counts while enabled, velocity up to {max(tp2)} counts/s "
          f"(the torque was integrated)")


def test_stop(frames, torque_of, n):
    rp = rpdo1(frames, n)
    driven = [x for x in rp if x[1] == 0x0F and x[2] == torque_of[n]]
    t_last_drive = driven[-1][0] if driven else None
    after = [x for x in rp if t_last_drive and x[0] > t_last_drive]
    cws = changes(x[1] for x in after)
    sws = changes(x[1] for x in tpdo1(frames, n) if t_last_drive and x[0] > t_last_drive)
    t_pre = next((t for t, c in nmt_of(frames, n) if c == 0x80 and t_last_drive and t > t_last_drive), None)
    stop_ok = cws[:2] == [0x02, 0x00] and all(x[2] == 0 for x in after) and \
        any(s & 0x6F == 0x07 for s in sws) and bool(sws) and sws[-1] & 0x4F == 0x40 and t_pre is not None
    check(stop_ok, f"node {n}: stop: controlwords {[hex(c) for c in cws]} with zero torque (0x2, 0x0 expected), "
          f"statuswords {[hex(s) for s in sws]} (Quick stop active, then Switch on disabled), NMT 0x80 "
          + ("sent" if t_pre else "missing"))
