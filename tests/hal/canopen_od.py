"""The object dictionary of a CiA 402 torque drive as python canopen builds it.

Shared by tests/hal/test_canopen_third_party_master.py (the dictionary of the
remote nodes that canopen's SDO client, PDO reader and BaseNode402 use
against wmr-sim-drives) and tests/hal/canopen_localnode_drives.py (the
dictionary of canopen LocalNode drives). The objects are the ones of
docs/can.md ("Boot", "Master heartbeat", "The drive does what it was told"):
CiA 301 communication objects incl. the PDO communication and mapping
objects, and the CiA 402 objects the master's boot script reads and writes.
Sizes follow wmr-sim-drives (an SDO write of another size is refused there
with 0x06070010).
"""
import canopen
from canopen.objectdictionary import ODRecord, ODVariable
from canopen.objectdictionary import datatypes as dt

DEVICE_TYPE = 0x00020192  # CiA 402 drive, servo
DEVICE_NAME = "wmr canopen LocalNode drive"  # longer than 4 bytes: segmented upload
SUPPORTED_MODES = (1 << 3) | (1 << 9)  # 0x6502: profile torque (bit 3), cyclic synchronous torque (bit 9)


def _var(name, index, sub, kind, access, default=0):
    v = ODVariable(name, index, sub)
    v.data_type = kind
    v.access_type = access
    v.default = default
    v.value = default
    if kind in (dt.INTEGER16, dt.INTEGER8, dt.UNSIGNED16, dt.INTEGER32, dt.UNSIGNED32, dt.UNSIGNED8):
        v.pdo_mappable = True
    return v


def _record(od, name, index, subs):
    r = ODRecord(name, index)
    for sub, sname, kind, access, default in subs:
        r.add_member(_var(sname, index, sub, kind, access, default))
    od.add_object(r)


def _pdo_comm(od, index, name, cob_id, trans_type, event_timer=False):
    """A PDO's communication record; with event_timer, sub 5 (an RPDO's
    deadline [ms], CiA 301) as the simulated drive has it for RPDO1."""
    subs = [(0, "Highest sub-index supported", dt.UNSIGNED8, "ro", 5 if event_timer else 2),
            (1, "COB-ID", dt.UNSIGNED32, "rw", cob_id),
            (2, "Transmission type", dt.UNSIGNED8, "rw", trans_type)]
    if event_timer:
        subs.append((5, "Event timer", dt.UNSIGNED16, "rw", 0))
    _record(od, name, index, subs)


def _pdo_map(od, index, name, entries):
    subs = [(0, "Number of mapped objects", dt.UNSIGNED8, "rw", len(entries))]
    for i in range(8):
        subs.append((i + 1, f"Mapping entry {i + 1}", dt.UNSIGNED32, "rw", entries[i] if i < len(entries) else 0))
    _record(od, name, index, subs)


def build(node_id, rated_torque_mnm=10000):
    """The dictionary of drive NODE_ID; defaults are the predefined connection set."""
    od = canopen.ObjectDictionary()
    od.node_id = node_id
    n = node_id
    for v in [
        _var("Device type", 0x1000, 0, dt.UNSIGNED32, "ro", DEVICE_TYPE),
        _var("Error register", 0x1001, 0, dt.UNSIGNED8, "ro", 0),
        _var("COB-ID SYNC", 0x1005, 0, dt.UNSIGNED32, "rw", 0x80),
        _var("Communication cycle period", 0x1006, 0, dt.UNSIGNED32, "rw", 0),
        _var("Manufacturer device name", 0x1008, 0, dt.VISIBLE_STRING, "const", DEVICE_NAME),
        _var("COB-ID EMCY", 0x1014, 0, dt.UNSIGNED32, "rw", 0x80 + n),
        _var("Producer heartbeat time", 0x1017, 0, dt.UNSIGNED16, "rw", 0),
        _var("Abort connection option code", 0x6007, 0, dt.INTEGER16, "rw", 2),
        _var("Error code", 0x603F, 0, dt.UNSIGNED16, "ro", 0),
        _var("Controlword", 0x6040, 0, dt.UNSIGNED16, "rw", 0),
        _var("Statusword", 0x6041, 0, dt.UNSIGNED16, "ro", 0),
        _var("Quick stop option code", 0x605A, 0, dt.INTEGER16, "rw", 6),
        _var("Modes of operation", 0x6060, 0, dt.INTEGER8, "rw", 0),
        _var("Modes of operation display", 0x6061, 0, dt.INTEGER8, "ro", 0),
        _var("Position actual value", 0x6064, 0, dt.INTEGER32, "ro", 0),
        _var("Velocity actual value", 0x606C, 0, dt.INTEGER32, "ro", 0),
        _var("Target torque", 0x6071, 0, dt.INTEGER16, "rw", 0),
        _var("Max torque", 0x6072, 0, dt.UNSIGNED16, "rw", 3000),  # per mille of 0x6076: 300 %, a common peak
        _var("Motor rated torque", 0x6076, 0, dt.UNSIGNED32, "rw", rated_torque_mnm),
        _var("Torque actual value", 0x6077, 0, dt.INTEGER16, "ro", 0),
        _var("Supported drive modes", 0x6502, 0, dt.UNSIGNED32, "ro", SUPPORTED_MODES),
    ]:
        od.add_object(v)
    _record(od, "Consumer heartbeat time", 0x1016, [
        (0, "Highest sub-index supported", dt.UNSIGNED8, "ro", 1),
        (1, "Consumer heartbeat time 1", dt.UNSIGNED32, "rw", 0),
    ])
    _record(od, "Identity object", 0x1018, [
        (0, "Highest sub-index supported", dt.UNSIGNED8, "ro", 4),
        (1, "Vendor-ID", dt.UNSIGNED32, "ro", 0),
        (2, "Product code", dt.UNSIGNED32, "ro", 0x402),
        (3, "Revision number", dt.UNSIGNED32, "ro", 1),
        (4, "Serial number", dt.UNSIGNED32, "ro", n),
    ])
    _record(od, "Interpolation time period", 0x60C2, [
        (0, "Highest sub-index supported", dt.UNSIGNED8, "ro", 2),
        (1, "Interpolation time period value", dt.UNSIGNED8, "rw", 1),
        (2, "Interpolation time index", dt.INTEGER8, "rw", -3),
    ])
    _pdo_comm(od, 0x1400, "RPDO1 communication parameter", 0x200 + n, 0xFF, event_timer=True)
    _pdo_map(od, 0x1600, "RPDO1 mapping parameter", [0x60400010])
    _pdo_comm(od, 0x1800, "TPDO1 communication parameter", 0x180 + n, 0xFF)
    _pdo_map(od, 0x1A00, "TPDO1 mapping parameter", [0x60410010])
    _pdo_comm(od, 0x1801, "TPDO2 communication parameter", 0x280 + n, 0xFF)
    _pdo_map(od, 0x1A01, "TPDO2 mapping parameter", [])
    return od
