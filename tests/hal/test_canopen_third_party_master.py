"""A third-party CANopen master (python canopen 2.4.1) against wmr-sim-drives, under pytest.

Run by tests/vcan/cases/214_canopen_sdo_client.sh on vcan in the guest; the
simulated drives run lock-step, so the plant advances one control period per
SYNC (canopen's SYNC producer here, 10 ms).

    python -m pytest -s test_canopen_third_party_master.py --iface vcan0 --nodes 1,2
                     --rated-torque-mnm 10000 [--consumer-ms 500] [--slack-ms 250] [--state-timeout-s 5]

(the options: tests/hal/conftest.py; without --iface every test is skipped).
The tests run in file order, one phase after the other, on one bus (the
session fixture `bus`); each phase leaves the drives as the next one needs
them. What canopen does, and what is compared (docs/can.md, "Boot", "Master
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

Each test prints what it compared (pytest -s) and asserts it with the same
words: node, object, the value expected and the one read. Where one action
serves several drives or checks (a reset, the heartbeat loss), a fixture
acts and keeps what it saw, and the tests after it judge it. Times are the
kernel receive stamps of the frames (python-can's SocketCAN timestamps).
"""
import struct
import threading
import time

import canopen
import pytest
from canopen.profiles.p402 import BaseNode402
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

import canopen_od

MASTER_ID = 127
SYNC_PERIOD_S = 0.010
HB_PERIOD_MS = 10
SDO_ERRORS = (SdoAbortedError, SdoCommunicationError)
REACTIONS = {1: (3, "QUICK STOP ACTIVE"), 2: (1, "FAULT")}  # node: (0x6007, the state it leads to)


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


class Bus:
    """canopen's Network on --iface, the recorder and the nodes the phases hand on."""

    def __init__(self, opt, ids):
        self.ids = ids
        self.rated_mnm = opt("--rated-torque-mnm")
        self.consumer_ms = opt("--consumer-ms")
        self.slack_ms = opt("--slack-ms")
        self.state_timeout_s = opt("--state-timeout-s")
        self.net = canopen.Network()
        self.net.connect(interface="socketcan", channel=opt("--iface"))
        watch = [0x700 + n for n in ids] + [0x580 + n for n in ids] + [0x80 + n for n in ids] + [0x700 + MASTER_ID]
        self.rec = Recorder(self.net, watch)
        self.nodes = {}  # node id -> the BaseNode402 in use (replaced by a fresh one after the PDO phase)
        for n in ids:
            self.nodes[n] = BaseNode402(n, canopen_od.build(n, self.rated_mnm))
            self.net.add_node(self.nodes[n])


@pytest.fixture(scope="session")
def bus(opt):
    if not opt("--iface"):
        pytest.skip("no --iface: these tests run in the vcan guest (tests/vcan/cases/214_canopen_sdo_client.sh)")
    t_start = time.time()
    b = Bus(opt, node_ids_of(opt))
    yield b
    b.net.disconnect()
    print(f"figures: {time.time() - t_start:.1f} s on the bus")


def node_ids_of(opt):
    return [int(x) for x in opt("--nodes").split(",")]


# --- SDO helpers: each returns what it saw; the tests assert -------------------------------------------------


def hexs(b):
    return b.hex(" ") if b is not None else "-"


def err_text(e):
    return f"abort 0x{e.code:08X}" if isinstance(e, SdoAbortedError) else f"error {e}"


def obj(index, sub):
    return f"0x{index:04X}:{sub:02X}"


def read_raw(node, index, sub, fmt):
    """(value, None), or (None, why): an abort, a timeout or a reply of another size than FMT."""
    try:
        data = node.sdo.upload(index, sub)
    except SDO_ERRORS as e:
        return None, f"got {err_text(e)}, expected a value"
    size = struct.calcsize(fmt)
    if len(data) != size:
        return None, f"{len(data)} bytes ({hexs(data)}), expected {size}"
    return struct.unpack(fmt, data)[0], None


def read_value(node, index, sub, fmt, what):
    """The value of INDEX:SUB; asserts that there is one."""
    v, why = read_raw(node, index, sub, fmt)
    assert why is None, f"node {node.id}: read {obj(index, sub)} {what}: {why}"
    return v


def write_then_read(node, index, sub, value, fmt):
    """What INDEX:SUB reads after writing VALUE, or the text of the abort / error of the write or the read."""
    try:
        node.sdo.download(index, sub, struct.pack(fmt, value))
    except SDO_ERRORS as e:
        return f"write {err_text(e)}"
    v, why = read_raw(node, index, sub, fmt)
    return v if why is None else f"read {why}"


def show(v):
    return f"{v} (0x{v & 0xFFFFFFFF:X})" if isinstance(v, int) else str(v)


def write_read_restore(node, index, sub, value, fmt, what, between=None):
    """Write VALUE, read it back, (BETWEEN()), restore the old value, read it back; asserts both read-backs."""
    old = read_value(node, index, sub, fmt, what + " (before)")
    back = write_then_read(node, index, sub, value, fmt)
    try:
        if between is not None and back == value:
            between()
    finally:
        restored = write_then_read(node, index, sub, old, fmt)
    msg = (f"node {node.id}: {obj(index, sub)} {what}: wrote {show(value)}, read back {show(back)}; "
           f"restored {show(old)}, read back {show(restored)}")
    print(msg)
    assert (back, restored) == (value, old), msg


# --- phase 1: NMT ----------------------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def reset(bus):
    """NMT reset node to each drive: {n: (the boot-up (stamp, data) or None, its time after the command [ms],
    canopen's NMT state right after it)}."""
    seen = {}
    for n, node in bus.nodes.items():
        t0 = time.time()
        node.nmt.send_command(0x81)
        got = bus.rec.wait(t0 - 0.001, 0x700 + n, lambda d: d == b"\x00", 2.0)
        seen[n] = (got, (got[0] - t0) * 1e3 if got else None, node.nmt.state)
    return seen


def test_boot_up_after_reset_node(reset, n):
    got, ms, _ = reset[n]
    msg = (f"node {n}: NMT reset node (000#81{n:02X}) -> boot-up 0x{0x700 + n:03X} [00]"
           + (f" after {ms:.1f} ms (limit 2000 ms)" if got else " not seen in 2 s"))
    print(msg)
    assert got is not None, msg


def test_nmt_state_after_boot_up(reset, n):
    state = reset[n][2]
    msg = f"node {n}: canopen's NMT state after the boot-up is {state}, expected PRE-OPERATIONAL"
    print(msg)
    assert state == "PRE-OPERATIONAL", msg


def heartbeat_gaps_ms(bus, n, window_s):
    t0 = time.time()
    time.sleep(window_s)
    ts = [t for t, _ in bus.rec.since(t0, 0x700 + n)]
    return len(ts), sorted((b - a) * 1e3 for a, b in zip(ts, ts[1:]))


@pytest.fixture(scope="session")
def heartbeat_100ms(bus, reset):
    """{n: (heartbeats seen, their sorted gaps [ms])} in 1.3 s of 0x1017 = 100 ms, filled by
    test_producer_heartbeat_time while 0x1017 holds 100 (between its write and its restore)."""
    return {}


def test_producer_heartbeat_time(bus, heartbeat_100ms, n):
    """0x1017 written, read back, (the period measured for the next test), restored; then 100 ms for the NMT
    tests."""
    node = bus.nodes[n]

    def measure():
        heartbeat_100ms[n] = heartbeat_gaps_ms(bus, n, 1.3)

    try:
        write_read_restore(node, 0x1017, 0, 100, "<H", "producer heartbeat time [ms]", between=measure)
    finally:
        node.sdo.download(0x1017, 0, struct.pack("<H", 100))


def test_heartbeat_period(heartbeat_100ms, n):
    assert n in heartbeat_100ms, f"node {n}: the heartbeat period was not measured (0x1017 = 100 not written)"
    count, gaps = heartbeat_100ms[n]
    msg = f"node {n}: {count} heartbeats in 1.3 s at 0x1017 = 100 ms (>= 9 expected)"
    if len(gaps) >= 8:
        med = gaps[len(gaps) // 2]
        msg = (f"node {n}: heartbeat period median {med:.1f} ms (min {gaps[0]:.1f}, max {gaps[-1]:.1f}) of "
               f"{count} heartbeats in 1.3 s, expected 100 +- 10 ms")
    print(msg)
    assert len(gaps) >= 8 and abs(gaps[len(gaps) // 2] - 100) <= 10, msg


@pytest.mark.parametrize("cmd, state, code", [("OPERATIONAL", 0x05, 0x01), ("PRE-OPERATIONAL", 0x7F, 0x80)],
                         ids=["start", "pre-operational"])
def test_nmt_command_heartbeat(bus, heartbeat_100ms, n, cmd, state, code):
    node = bus.nodes[n]
    t0 = time.time()
    node.nmt.state = cmd
    got = bus.rec.wait(t0, 0x700 + n, lambda d: d == bytes([state]), 1.0)
    msg = (f"node {n}: NMT 000#{code:02X}{n:02X} ({cmd}) -> heartbeat [{state:02X}]"
           + (f" after {(got[0] - t0) * 1e3:.1f} ms" if got else " not seen in 1 s"))
    print(msg)
    assert got is not None, msg


# --- phase 2: the objects, by canopen's SDO client -------------------------------------------------------------

# (index, sub, format, what, the value expected as a function of (n, bus) or None, a property it has or None)
READS = [
    (0x1000, 0, "<I", "device type (low word 402)", None, lambda v: v & 0xFFFF == 402),
    (0x1001, 0, "<B", "error register", None, None),
    (0x1018, 0, "<B", "identity: highest subindex 1..4", None, lambda v: 1 <= v <= 4),
    (0x1005, 0, "<I", "COB-ID SYNC: consumer (bit 30 clear) of 0x080", None, lambda v: v & 0x400007FF == 0x80),
    (0x1014, 0, "<I", "COB-ID EMCY: valid, 0x080 + node", lambda n, b: 0x80 + n, None),
    (0x6076, 0, "<I", "motor rated torque [mN m]", lambda n, b: b.rated_mnm, None),
    (0x6502, 0, "<I", "supported drive modes: bit 3 (pt) and bit 9 (cst) set", None,
     lambda v: v & canopen_od.SUPPORTED_MODES == canopen_od.SUPPORTED_MODES),
    (0x1400, 0, "<B", "RPDO1 communication: highest subindex 5 (the event timer)", lambda n, b: 5, None),
]


@pytest.mark.parametrize("index, sub, fmt, what, value_of, holds", READS, ids=[obj(r[0], r[1]) for r in READS])
def test_read(bus, n, index, sub, fmt, what, value_of, holds):
    v = read_value(bus.nodes[n], index, sub, fmt, what)
    msg = f"node {n}: read {obj(index, sub)} {what} = {show(v)}"
    if value_of is None:
        print(msg)
        assert holds is None or holds(v), msg
    else:
        want = value_of(n, bus)
        msg += f", expected {show(want)}"
        print(msg)
        assert v == want, msg


@pytest.mark.parametrize("sub", [1, 2, 3, 4])
def test_identity(bus, n, sub):
    node = bus.nodes[n]
    sub0 = read_value(node, 0x1018, 0, "<B", "identity: highest subindex")
    if sub > sub0:
        pytest.skip(f"node {n}: 0x1018:00 = {sub0}, no subindex {sub}")
    v = read_value(node, 0x1018, sub, "<I", "identity")
    print(f"node {n}: read {obj(0x1018, sub)} identity = 0x{v:X} ({v})")


@pytest.mark.parametrize("index, what", [(0x1005, "COB-ID SYNC"), (0x1014, "COB-ID EMCY")], ids=["0x1005", "0x1014"])
def test_write_own_value(bus, n, index, what):
    """CiA 301 lets 0x1005 / 0x1014 be rw or const: a write of the value it has is acknowledged (then it reads
    back) or refused as read-only (0x06010002); anything else fails."""
    node = bus.nodes[n]
    value = 0x80 if index == 0x1005 else 0x80 + n
    try:
        node.sdo.download(index, 0, struct.pack("<I", value))
        v, why = read_raw(node, index, 0, "<I")
        got = v if why is None else why
        msg = f"node {n}: write of its own value 0x{value:X} to {obj(index, 0)} {what}: acknowledged, reads {show(got)}"
        ok = got == value
    except SDO_ERRORS as e:
        msg = (f"node {n}: write of its own value 0x{value:X} to {obj(index, 0)} {what}: {err_text(e)} "
               "(0x06010002 read-only, or an acknowledge, expected)")
        ok = isinstance(e, SdoAbortedError) and e.code == 0x06010002
    print(msg)
    assert ok, msg


def test_device_name_segmented(bus, n):
    """0x1008 by canopen's upload; the server's replies show whether it was segmented."""
    node = bus.nodes[n]
    t0 = time.time()
    try:
        data, err = node.sdo.upload(0x1008, 0), None
    except SDO_ERRORS as e:
        data, err = None, e
    replies = [d for _, d in bus.rec.since(t0 - 0.001, 0x580 + n)]
    first = replies[0][0] if replies else None
    desc = f"replies {' | '.join(hexs(d) for d in replies[:6])}"
    assert err is None, f"node {n}: read 0x1008:00 device name: {err_text(err)}, expected a segmented upload ({desc})"
    segmented = first is not None and first & 0xE2 == 0x40 and len(replies) >= 2
    msg = (f"node {n}: read 0x1008:00 device name '{data.decode('latin-1')}' ({len(data)} bytes) by segmented "
           f"upload: initiate reply command 0x{first or 0:02X} (0x41 expected, e bit clear), "
           f"{len(replies) - 1} segments")
    print(msg)
    assert len(data) > 4 and segmented, msg


# (index, sub, the value written, format, what)
WRITABLE = [
    (0x1016, 1, (MASTER_ID << 16) | 1234, "<I", "consumer heartbeat time"),
    (0x6007, 0, 1, "<h", "abort connection option code"),
    (0x60C2, 1, 2, "<B", "interpolation time period value"),
    (0x60C2, 2, -4, "<b", "interpolation time index"),
    (0x1006, 0, 2000, "<I", "communication cycle period [us]"),
    (0x1400, 5, 250, "<H", "RPDO1 event timer (deadline) [ms]"),
]


@pytest.mark.parametrize("index, sub, value, fmt, what", WRITABLE, ids=[obj(w[0], w[1]) for w in WRITABLE])
def test_write_read_restore(bus, n, index, sub, value, fmt, what):
    write_read_restore(bus.nodes[n], index, sub, value, fmt, what)


@pytest.mark.parametrize("mode", [4, 10], ids=["pt", "cst"])  # cst last: the mode the enable phase uses
def test_mode_of_operation(bus, n, mode):
    node = bus.nodes[n]
    written = write_then_read(node, 0x6060, 0, mode, "<b")
    display = read_raw(node, 0x6061, 0, "<b")
    display = display[0] if display[1] is None else display[1]
    msg = (f"node {n}: 0x6060:00 modes of operation = {mode}: reads {show(written)}, "
           f"0x6061:00 modes of operation display {show(display)}; expected {mode}, {mode}")
    print(msg)
    assert (written, display) == (mode, mode), msg


# (what, the abort code expected, the request as a function of the node)
ABORTS = [
    ("read of the missing object 0x2000:00", 0x06020000, lambda nd: nd.sdo.upload(0x2000, 0)),
    ("read of the missing subindex 0x1018:10", 0x06090011, lambda nd: nd.sdo.upload(0x1018, 0x10)),
    ("write of the read-only 0x1000:00", 0x06010002,
     lambda nd: nd.sdo.download(0x1000, 0, struct.pack("<I", 0x00020192))),
    ("write of 4 bytes to the u16 0x6007:00", 0x06070010, lambda nd: nd.sdo.download(0x6007, 0, struct.pack("<I", 3))),
    ("write of 1 byte to the u32 0x1006:00", 0x06070010, lambda nd: nd.sdo.download(0x1006, 0, b"\x01")),
]


@pytest.mark.parametrize("what, code, request_", ABORTS, ids=["0x2000", "0x1018:10", "ro-0x1000", "size-0x6007",
                                                             "size-0x1006"])
def test_abort_code(bus, n, what, code, request_):
    try:
        request_(bus.nodes[n])
        msg = f"node {n}: {what}: no abort, expected 0x{code:08X}"
        ok = False
    except SdoAbortedError as e:
        msg = f"node {n}: {what}: abort 0x{e.code:08X}, expected 0x{code:08X}"
        ok = e.code == code
    except SdoCommunicationError as e:
        msg = f"node {n}: {what}: {e}, expected abort 0x{code:08X}"
        ok = False
    print(msg)
    assert ok, msg


# --- phase 3: the PDO configuration ----------------------------------------------------------------------------


def expected_maps(n):
    """(kind, number, COB-ID, [(index, sub, bits)]) of the master's mapping (docs/can.md, "Boot")."""
    return [("rpdo", 1, 0x200 + n, [(0x6040, 0, 16), (0x6071, 0, 16)]),
            ("tpdo", 1, 0x180 + n, [(0x6041, 0, 16), (0x6064, 0, 32)]),
            ("tpdo", 2, 0x280 + n, [(0x606C, 0, 32)])]


PDOS = [("rpdo", 1), ("tpdo", 1), ("tpdo", 2)]


def fmt_map(entries):
    return "[" + ", ".join(f"0x{i:04X}:{s:02X}/{b}" for i, s, b in entries) + "]"


def test_pdo_defaults_read(bus, n):
    node = bus.nodes[n]
    err = None
    try:
        node.tpdo.read()
        node.rpdo.read()
    except (SdoAbortedError, SdoCommunicationError, KeyError) as e:
        err = e
    assert err is None, f"node {n}: canopen tpdo.read()/rpdo.read() of the defaults failed: {err!r}"
    desc = "; ".join(f"{kind}{k} 0x{m.cob_id:03X} {'valid' if m.enabled else 'invalid'} type {m.trans_type} "
                     f"[{', '.join(f'0x{v.index:04X}:{v.subindex:02X}/{v.length}' for v in m.map)}]"
                     for kind, maps in (("RPDO", node.rpdo), ("TPDO", node.tpdo)) for k, m in maps.map.items())
    print(f"node {n}: PDO defaults read by canopen: {desc}")


@pytest.mark.parametrize("kind, k", PDOS, ids=[f"{kind}{k}" for kind, k in PDOS])
def test_pdo_save(bus, n, kind, k):
    _, _, cob, entries = next(e for e in expected_maps(n) if e[:2] == (kind, k))
    m = getattr(bus.nodes[n], kind)[k]
    m.clear()
    for idx, sub, _ in entries:
        m.add_variable(idx, sub)
    m.cob_id = cob
    m.trans_type = 1
    m.enabled = True
    err = None
    try:
        m.save()
    except SDO_ERRORS as e:
        err = e
    msg = (f"node {n}: canopen PdoMap.save() of {kind.upper()}{k} (invalidate, type 1, sub0 = 0, entries, "
           f"sub0 = {len(entries)}, validate): " + ("accepted" if err is None else str(err)))
    print(msg)
    assert err is None, msg


@pytest.fixture(scope="session")
def fresh(bus):
    """A fresh BaseNode402 per drive in place of the one that configured the PDOs: it reads them from the drive
    (setup_402_state_machine(read_pdos=True)). {n: the exception it raised or None}."""
    errors = {}
    for n in bus.ids:
        del bus.net[n]
        f = BaseNode402(n, canopen_od.build(n, bus.rated_mnm))
        bus.net.add_node(f)
        errors[n] = None
        try:
            f.nmt.wait_for_heartbeat(2.0)  # its NMT state, which setup_402_state_machine() asserts
            f.setup_402_state_machine(read_pdos=True)
        except (SdoAbortedError, SdoCommunicationError, KeyError, AssertionError, canopen.nmt.NmtError) as e:
            errors[n] = e
        f.TIMEOUT_SWITCH_STATE_FINAL = bus.state_timeout_s
        f.TIMEOUT_SWITCH_STATE_SINGLE = bus.state_timeout_s / 2
        f.TIMEOUT_CHECK_TPDO = 1.0
        bus.nodes[n] = f
    return errors


def test_pdo_setup_402_state_machine(bus, fresh, n):
    e = fresh[n]
    assert e is None, (f"node {n}: BaseNode402.setup_402_state_machine(read_pdos=True) in NMT state "
                       f"{bus.nodes[n].nmt.state}: {type(e).__name__} {e}")


@pytest.mark.parametrize("kind, k", PDOS, ids=[f"{kind}{k}" for kind, k in PDOS])
def test_pdo_read_back(bus, fresh, n, kind, k):
    _, _, cob, entries = next(e for e in expected_maps(n) if e[:2] == (kind, k))
    m = getattr(bus.nodes[n], kind)[k]
    got = [(v.index, v.subindex, v.length) for v in m.map]
    msg = (f"node {n}: {kind}.read() of {kind.upper()}{k}: COB-ID 0x{m.cob_id or 0:03X} "
           f"{'valid' if m.enabled else 'invalid'} type {m.trans_type} {fmt_map(got)}; "
           f"expected 0x{cob:03X} valid type 1 {fmt_map(entries)}")
    print(msg)
    assert m.cob_id == cob and m.enabled and m.trans_type == 1 and got == entries, msg


# --- phase 4: the master heartbeat producer, SYNC, CiA 402 enable ----------------------------------------------


@pytest.fixture(scope="session")
def producer(bus, fresh):
    """A canopen LocalNode as the master's heartbeat producer (every HB_PERIOD_MS)."""
    p = canopen.LocalNode(MASTER_ID, canopen.ObjectDictionary())
    bus.net.add_node(p)
    p.nmt.state = "OPERATIONAL"
    p.nmt.start_heartbeat(HB_PERIOD_MS)
    yield p
    p.nmt.stop_heartbeat()


def test_consumer_heartbeat_time(bus, producer, n):
    """0x1016:01 = the producer's id << 16 | --consumer-ms: the watchdog of the heartbeat-loss phase."""
    value = (MASTER_ID << 16) | bus.consumer_ms
    back = write_then_read(bus.nodes[n], 0x1016, 1, value, "<I")
    msg = f"node {n}: 0x1016:01 consumer heartbeat time (watchdog): wrote {show(value)}, read back {show(back)}"
    print(msg)
    assert back == value, msg


@pytest.fixture(scope="session")
def sync(bus, producer):
    """canopen's SYNC producer; at its end the drives go back to pre-operational (their RPDO1 stopped first)."""
    bus.net.sync.start(SYNC_PERIOD_S)
    yield
    bus.net.sync.stop()
    for f in bus.nodes.values():
        if f.rpdo[1].enabled:
            f.rpdo[1].stop()
        f.nmt.state = "PRE-OPERATIONAL"


@pytest.fixture(scope="session")
def operational(bus, fresh, sync):
    """BaseNode402.op_mode = CST, NMT start, RPDO1 (controlword 0, torque 0) sent on SYNC.
    {n: canopen's op_mode read back, or the exception it raised}."""
    modes = {}
    for n, node in bus.nodes.items():
        try:
            node.op_mode = "CYCLIC SYNCHRONOUS TORQUE"
            modes[n] = node.op_mode
        except (SdoAbortedError, SdoCommunicationError, TypeError, KeyError) as e:
            modes[n] = e
        node.nmt.state = "OPERATIONAL"
    for node in bus.nodes.values():
        if node.rpdo[1].enabled and len(node.rpdo[1].map) == 2:
            node.rpdo[1]["Controlword"].raw = 0
            node.rpdo[1]["Target torque"].raw = 0
            node.rpdo[1].start(SYNC_PERIOD_S)
    return modes


def test_op_mode_cst(operational, n):
    got = operational[n]
    msg = (f"node {n}: BaseNode402.op_mode = CST (checks 0x6502, writes 0x6060, reads 0x6061): "
           + (f"reads {got}" if isinstance(got, str) else f"raised {type(got).__name__}: {got}"))
    print(msg)
    assert got == "CYCLIC SYNCHRONOUS TORQUE", msg


@pytest.fixture(scope="session")
def enabled(bus, operational):
    """BaseNode402.state = OPERATION ENABLED, drive by drive: {n: (ok, what was seen)}."""
    seen = {}
    for n, node in bus.nodes.items():
        t0 = time.time()
        if 0x6040 not in node.rpdo_pointers or 0x6041 not in node.tpdo_pointers:
            seen[n] = (False, f"node {n}: BaseNode402 found no controlword in an RPDO / statusword in a TPDO: "
                              "not enabled")
            continue
        try:
            node.state = "OPERATION ENABLED"
        except (RuntimeError, ValueError) as e:
            seen[n] = (False, f"node {n}: BaseNode402.state = 'OPERATION ENABLED': {e} (statusword "
                              f"0x{node.statusword:04X}, state {node.state})")
            continue
        node.check_statusword(1.0)
        sw = node.statusword
        seen[n] = (node.state == "OPERATION ENABLED" and sw & 0x1000 != 0,
                   f"node {n}: BaseNode402 state {node.state} after {(time.time() - t0) * 1e3:.0f} ms, statusword "
                   f"0x{sw:04X}; expected OPERATION ENABLED, bit 12 set (follows the target in CST)")
    return seen


def test_operation_enabled(enabled, n):
    ok, msg = enabled[n]
    print(msg)
    assert ok, msg


def test_torque_moves_wheel(bus, enabled, n):
    if not enabled[n][0]:
        pytest.skip(f"node {n} not enabled (test_operation_enabled)")
    node = bus.nodes[n]
    node.check_statusword(1.0)
    p0 = node.tpdo_values.get(0x6064, 0)
    node.rpdo[1]["Target torque"].raw = 50  # per mille of 0x6076
    time.sleep(0.4)
    node.check_statusword(1.0)
    p1, v1 = node.tpdo_values.get(0x6064, 0), node.tpdo_values.get(0x606C, 0)
    node.rpdo[1]["Target torque"].raw = 0
    msg = (f"node {n}: target torque 50 per mille for 0.4 s by RPDO1: TPDO1 position {p0} -> {p1} counts, "
           f"TPDO2 velocity {v1} counts/s (both increase)")
    print(msg)
    assert p1 > p0 and v1 > 0, msg


# --- phase 5: the master's heartbeat lost, back, a fault reset -------------------------------------------------


def test_abort_connection_option(bus, fresh, n):
    """0x6007 = the reaction REACTIONS assigns to the drive."""
    opt_code = REACTIONS[n][0]
    back = write_then_read(bus.nodes[n], 0x6007, 0, opt_code, "<h")
    msg = f"node {n}: 0x6007:00 abort connection option code: wrote {opt_code}, read back {show(back)}"
    print(msg)
    assert back == opt_code, msg


@pytest.fixture(scope="session")
def heartbeat_lost(bus, producer, enabled):
    """The master dies: its heartbeat and its RPDO stop together; the SYNC goes on (a bus observer's, as in case
    211) so that the TPDOs show the drives' state. {"last_hb": its last frame or None, "stop_ms": how long before
    the stop call, n: (canopen's EMCY 0x8130 or None, the EMCY codes logged, state, statusword)}."""
    if not all(ok for ok, _ in enabled.values()):
        pytest.skip("heartbeat-loss checks not run: the drives were not enabled by BaseNode402")
    for node in bus.nodes.values():
        node.emcy.reset()
    producer.nmt.stop_heartbeat()
    for node in bus.nodes.values():
        node.rpdo[1].stop()
    t_stop = time.time()
    time.sleep(0.05)
    hb = bus.rec.since(t_stop - 1.0, 0x700 + MASTER_ID)
    seen = {"last_hb": hb[-1][0] if hb else None, "stop_ms": (t_stop - hb[-1][0]) * 1e3 if hb else None}
    last_hb = hb[-1][0] if hb else t_stop
    deadline = time.time() + (bus.consumer_ms + bus.slack_ms) / 1e3 + 1.0
    for n, node in bus.nodes.items():
        got = None
        while time.time() < deadline and got is None:
            got = next((e for e in node.emcy.log if e.code == 0x8130), None)
            time.sleep(0.01)
        if got is not None:
            node.check_statusword(1.0)
            node.check_statusword(1.0)
        seen[n] = (got, (got.timestamp - last_hb) * 1e3 if got else None, [hex(e.code) for e in node.emcy.log],
                   node.state, node.statusword)
    return seen


def test_master_heartbeat_stopped(heartbeat_lost):
    ms = heartbeat_lost["stop_ms"]
    msg = f"master heartbeat 0x{0x700 + MASTER_ID:03X} stopped; " + (
        f"its last frame {ms:.1f} ms before the stop call" if ms is not None else "none seen in the 1 s before")
    print(msg)
    assert ms is not None, msg


def test_emcy_8130_after_consumer_time(bus, heartbeat_lost, n):
    got, d, log, _, _ = heartbeat_lost[n]
    lo, hi = bus.consumer_ms - 1, bus.consumer_ms + bus.slack_ms
    assert got is not None, (f"node {n}: no EMCY 0x8130 within {hi} ms + 1 s of the last heartbeat "
                             f"(canopen's EMCY log: {log})")
    msg = (f"node {n}: canopen EMCY consumer: 0x{got.code:04X} register 0x{got.register:02X} {d:.1f} ms after "
           f"the last heartbeat (bound [{lo}, {hi}] ms, register bits 0 and 4)")
    print(msg)
    assert lo <= d <= hi and got.register & 0x11 == 0x11, msg


def test_loss_reaction(heartbeat_lost, n):
    got, _, _, state, sw = heartbeat_lost[n]
    opt_code, want = REACTIONS[n]
    msg = f"node {n}: 0x6007 = {opt_code}: state {state} (statusword 0x{sw:04X}), expected {want}" + (
        "" if got else " (no EMCY 0x8130 seen)")
    print(msg)
    assert state == want, msg


@pytest.fixture(scope="session")
def heartbeat_back(bus, producer, heartbeat_lost):
    """The master is back: heartbeat, RPDO1 with controlword 0x00 (disable voltage) first.
    {n: the EMCY frames of the drive within 2 s, the first 0x0000 (stamp, data) or None, its time [ms]}."""
    for node in bus.nodes.values():
        node.emcy.reset()
    t0 = time.time()
    producer.nmt.start_heartbeat(HB_PERIOD_MS)
    for node in bus.nodes.values():
        node.rpdo[1]["Controlword"].raw = 0x00
        node.rpdo[1]["Target torque"].raw = 0
        node.rpdo[1].start(SYNC_PERIOD_S)
    got = bus.rec.wait(t0, 0x81, lambda d: d[:2] == b"\x00\x00", 2.0)
    return {1: got, "ms": (got[0] - t0) * 1e3 if got else None, 2: bus.rec.since(t0, 0x82)}


def test_heartbeat_back_emcy_reset_quick_stopped(heartbeat_back):
    got = heartbeat_back[1]
    msg = "node 1 (quick stopped): heartbeat back -> EMCY 0x0000 " + (
        f"after {heartbeat_back['ms']:.1f} ms: {hexs(got[1])}" if got else "not seen in 2 s")
    print(msg)
    assert got is not None, msg


def test_heartbeat_back_no_emcy_reset_in_fault(heartbeat_back):
    f = heartbeat_back[2]
    msg = f"node 2 (Fault): heartbeat back -> no EMCY 0x0000 while in Fault ({len(f)} EMCY: " + \
        ", ".join(hexs(d) for _, d in f) + ")"
    print(msg)
    assert not any(d[:2] == b"\x00\x00" for _, d in f), msg


@pytest.fixture(scope="session")
def fault_reset(bus, heartbeat_back):
    """Node 2: controlword 0x00 -> 0x80 (fault reset, rising edge) by RPDO1, then 0x00.
    {"emcy": the first EMCY 0x0000 (stamp, data) or None, "ms", "log": canopen's EMCY codes, "state", "sw"}."""
    node = bus.nodes[2]
    t0 = time.time()
    node.controlword = 0x00
    time.sleep(0.1)
    node.controlword = 0x80
    got = bus.rec.wait(t0, 0x82, lambda d: d[:2] == b"\x00\x00", 2.0)
    seen = {"emcy": got, "ms": (got[0] - t0) * 1e3 if got else None}
    time.sleep(0.1)
    node.controlword = 0x00
    node.check_statusword(1.0)
    node.check_statusword(1.0)
    seen.update(log=[hex(e.code) for e in node.emcy.log], state=node.state, sw=node.statusword)
    return seen


def test_fault_reset_emcy_0000(fault_reset):
    got = fault_reset["emcy"]
    msg = "node 2: fault reset (controlword 0x00 -> 0x80 by RPDO1) -> EMCY 0x0000 " + (
        f"after {fault_reset['ms']:.1f} ms: {hexs(got[1])}" if got else "not seen in 2 s")
    print(msg)
    assert got is not None, msg


def test_fault_reset_emcy_consumer_logged(fault_reset):
    log = fault_reset["log"]
    msg = f"node 2: canopen's EMCY consumer logged the error reset 0x0000 (log {log})"
    print(msg)
    assert "0x0" in log, msg


def test_fault_reset_state(fault_reset):
    msg = (f"node 2: after the fault reset state {fault_reset['state']} (statusword 0x{fault_reset['sw']:04X}), "
           "expected SWITCH ON DISABLED")
    print(msg)
    assert fault_reset["state"] == "SWITCH ON DISABLED", msg


# --- the end: the watchdog back at its reset values before the producer stops ----------------------------------


@pytest.mark.parametrize("index, sub, value, fmt, what", [
    (0x1016, 1, 0, "<I", "consumer heartbeat time (restore)"),
    (0x6007, 0, 2, "<h", "abort connection option code (restore)")], ids=["0x1016:01", "0x6007"])
def test_watchdog_restored(bus, fresh, n, index, sub, value, fmt, what):
    back = write_then_read(bus.nodes[n], index, sub, value, fmt)
    msg = f"node {n}: {obj(index, sub)} {what}: wrote {value}, read back {show(back)}"
    print(msg)
    assert back == value, msg
