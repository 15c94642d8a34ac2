#!/usr/bin/env python3
"""Two CiA 402 drives built on a third-party CANopen library: python canopen's LocalNode.

Run by tests/vcan/cases/215_canopen_localnode_drives.sh: the project's master
(wmr-can-master) boots, enables, drives and stops them over vcan; the case
judges the candump log with tests/hal/test_canopen_localnode_drives.py (pytest).

    canopen_localnode_drives.py run --iface vcan0 --nodes 1,2 --rated-torque-mnm 10000 --duration S

What canopen does here (its code, not the project's): the SDO server
(expedited and segmented, its own abort codes: a missing object, a
read-only object, a wrong size), the NMT slave (state from the NMT
commands), the heartbeat producer (started by an SDO write of 0x1017, sent
by the kernel's broadcast manager), the object dictionary and its data
store. What this script adds on top, as a drive's firmware would: a boot-up
frame and the reset of the communication objects (0x1000-0x1FFF; all
objects on reset node) on NMT reset communication / reset node (LocalNode
sends a boot-up only on a local state change, and keeps what the master
wrote); 0x6061 mirrors 0x6060; a CiA 402 state machine (controlword from
RPDO1, transitions 2-12 and 15, fault reset on the rising edge of bit 7, quick
stop with 0x605A = 6: brake and stay in Quick stop active); on each SYNC in
NMT operational the RPDO received before it is applied, the torque
(0x6071 per mille of 0x6076, in Operation enabled only) is integrated into a
velocity and position (motor inertia 0.001 kg m^2, period from 0x1006), and
the TPDOs are packed from the mapping the master wrote (0x1800/0x1A00,
0x1801/0x1A01, transmission type 1..240: every n-th SYNC).

With --hb-after-reply the heartbeat producer is started right after the SDO
response to the write of 0x1017 rather than inside the write (LocalNode's
NmtSlave.on_write puts its first 0x00 heartbeat on the bus before the
response): a drive whose first heartbeat follows the response.

The LocalNode keeps its NMT state 0x00 (Initialising) after a reset until
the master starts it, and its heartbeat reports 0x00 from the write of 0x1017
on until NMT start: a drive that behaves so (docs/can.md, "Telling a
boot-up from a heartbeat").

What a test with these drives can show: that the master's boot script, NMT,
enable, PDO exchange and stop work against an SDO server, NMT slave and
heartbeat producer the project did not write, with the LocalNode's 0x00
heartbeats, and that every object the master writes is stored and reads back
as written. What it cannot show: LocalNode has no heartbeat consumer, so
0x1016:01 and 0x6007 are stored and read back but never acted on (the drives'
reaction to a dead master cannot be shown here: case 211 shows it on the
simulated drives); 0x60C2 and 0x1006 are stored, 0x1006 only sets the
integration step, no SYNC window is watched; the RPDO1 event timer 0x1400:05
is stored and read back, no RPDO deadline is watched (case 217 shows both
watches on the simulated drives); 0x6007/0x605A/0x6072 do not
limit anything; no EMCY is sent (no fault is modelled); the PDO engine is
this script's, not canopen's; timing is python's under emulation, not a
drive's.
"""
import argparse
import math
import signal
import sys
import threading

import canopen

sys.path.insert(0, __import__("os").path.dirname(__file__))
import canopen_od  # noqa: E402

INERTIA = 0.001  # kg m^2 at the motor
COUNTS_PER_REV = 16384

SOD, RTSO, SO, OE, QSA, FAULT = "Switch on disabled", "Ready to switch on", "Switched on", \
    "Operation enabled", "Quick stop active", "Fault"
STATUS = {SOD: 0x0240, RTSO: 0x0221, SO: 0x0233, OE: 0x0237, QSA: 0x0217, FAULT: 0x0218}
LIVE = (0x6041, 0x6061, 0x6064, 0x606C, 0x6077)


class Drive:
    """A LocalNode with a CiA 402 state machine and the plant of one wheel's motor."""

    def __init__(self, network, node_id, rated_mnm, hb_after_reply=False):
        self.id = node_id
        self.rated_mnm = rated_mnm
        self.net = network
        self.node = canopen.LocalNode(node_id, canopen_od.build(node_id, rated_mnm))
        network.add_node(self.node)
        self.node.add_read_callback(self.on_read)
        if hb_after_reply:
            self.defer_heartbeat()
        network.subscribe(0x000, self.on_nmt)
        self.lock = threading.RLock()
        self.rpdo_id = None
        self.stats = {"syncs": 0, "rpdos": 0, "tpdos": 0, "resets": 0}
        self.reset_application()
        self.boot_up()

    def defer_heartbeat(self):
        """--hb-after-reply: the heartbeat producer starts after the SDO response to the write of 0x1017.

        LocalNode starts it inside the write (NmtSlave.on_write, a write callback of its SDO server),
        so its first heartbeat is on the bus before the response; here the same call is made once
        the response is sent."""
        nmt = self.node.nmt
        self.node._write_callbacks.remove(nmt.on_write)
        pending = []
        self.node.add_write_callback(lambda index, data, **kw: pending.append(data) if index == 0x1017 else None)
        send = self.node.sdo.send_response

        def send_response(response):
            send(response)
            while pending:
                nmt.on_write(index=0x1017, data=pending.pop(0))
        self.node.sdo.send_response = send_response

    # objects
    def raw(self, index, sub=0):
        """An object's value through the LocalNode's own SDO server (stored, else its default)."""
        if isinstance(self.node.object_dictionary[index], canopen.objectdictionary.ODRecord):
            return self.node.sdo[index][sub].raw
        return self.node.sdo[index].raw

    def on_read(self, index, subindex, od):
        with self.lock:
            if index == 0x6041:
                return self.statusword()
            if index == 0x6061:
                return self.raw(0x6060)
            if index == 0x6064:
                return int(round(self.pos))
            if index == 0x606C:
                return int(round(self.vel))
            if index == 0x6077:
                return self.torque_pm
        return None

    def reset_application(self):
        with self.lock:
            self.state = SOD
            self.cw = 0
            self.target_pm = 0
            self.torque_pm = 0
            self.pos = 0.0
            self.vel = 0.0
            self.pending = None
            self.sync_count = {}
            for index in [i for i in self.node.data_store if i >= 0x2000]:
                del self.node.data_store[index]

    def reset_communication(self):
        with self.lock:
            for index in [i for i in self.node.data_store if i < 0x2000]:
                del self.node.data_store[index]
            self.node.nmt.stop_heartbeat()  # 0x1017 is back at its default, 0
            self.set_rpdo_id(None)

    def boot_up(self):
        # LocalNode's own boot-up: NMT state 0x00 and the frame 0x700+n [00]; it stays in 0x00 until started
        self.node.nmt.send_command(0x82)

    def on_nmt(self, can_id, data, timestamp):
        if len(data) != 2 or data[1] not in (0, self.id):
            return
        cmd = data[0]
        if cmd in (0x81, 0x82):
            self.stats["resets"] += 1
            if cmd == 0x81:
                self.reset_application()
            self.reset_communication()
            self.boot_up()
        elif cmd == 0x01:
            cob = self.raw(0x1400, 1)
            self.set_rpdo_id(None if cob & 0x80000000 else cob & 0x7FF)

    def set_rpdo_id(self, cob):
        if self.rpdo_id is not None:
            self.net.unsubscribe(self.rpdo_id, self.on_rpdo)
        self.rpdo_id = cob
        if cob is not None:
            self.net.subscribe(cob, self.on_rpdo)

    # PDOs
    def mapping(self, index):
        return [self.raw(index, s) for s in range(1, self.raw(index, 0) + 1)]

    def on_rpdo(self, can_id, data, timestamp):
        with self.lock:
            self.pending = bytes(data)
            self.stats["rpdos"] += 1

    def apply_rpdo(self, data):
        bit = 0
        for entry in self.mapping(0x1600):
            index, size = entry >> 16, (entry & 0xFF) // 8
            if bit // 8 + size > len(data):
                return  # a short RPDO is not applied
            v = int.from_bytes(data[bit // 8:bit // 8 + size], "little", signed=index == 0x6071)
            if index == 0x6040:
                self.controlword(v)
            elif index == 0x6071:
                self.target_pm = v
            bit += size * 8

    def tpdos(self):
        out = []
        for k, (comm, mapidx) in enumerate(((0x1800, 0x1A00), (0x1801, 0x1A01))):
            cob, ttype = self.raw(comm, 1), self.raw(comm, 2)
            if cob & 0x80000000 or not 1 <= ttype <= 240:
                continue
            n = self.sync_count.get(k, 0) + 1
            self.sync_count[k] = n
            if n % ttype:
                continue
            payload = b""
            for entry in self.mapping(mapidx):
                index, size = entry >> 16, (entry & 0xFF) // 8
                v = self.on_read(index, 0, None)
                v = self.raw(index) if v is None else v
                payload += (v & ((1 << (8 * size)) - 1)).to_bytes(size, "little")
            out.append((cob & 0x7FF, payload))
        return out

    def on_sync(self):
        """Apply the RPDO received before this SYNC, advance the plant, send the TPDOs."""
        if self.node.nmt.state != "OPERATIONAL":
            return
        with self.lock:
            self.stats["syncs"] += 1
            if self.pending is not None:
                self.apply_rpdo(self.pending)
                self.pending = None
            self.plant_step()
            frames = self.tpdos()
        for cob, payload in frames:
            self.net.send_message(cob, payload)
            self.stats["tpdos"] += 1

    def plant_step(self):
        period_us = self.raw(0x1006) or 1000
        dt = period_us * 1e-6
        rated = self.rated_mnm / 1000.0
        omega = self.vel * 2 * math.pi / COUNTS_PER_REV
        if self.state == OE:
            self.torque_pm = max(-1000, min(1000, self.target_pm))
        elif self.state == QSA:  # brake to standstill at rated torque, stay in Quick stop active
            need = -omega * INERTIA / dt / rated * 1000
            self.torque_pm = int(max(-1000, min(1000, need)))
        else:
            self.torque_pm = 0
        omega += self.torque_pm / 1000.0 * rated / INERTIA * dt
        self.vel = omega * COUNTS_PER_REV / (2 * math.pi)
        self.pos += self.vel * dt

    # CiA 402 state machine (controlword commands)
    def controlword(self, cw):
        edge = cw & 0x80 and not self.cw & 0x80
        self.cw = cw
        s = self.state
        if s == FAULT:
            if edge:
                self.state = SOD
            return
        if cw & 0x82 == 0x00:  # disable voltage: 7, 9, 10, 12
            self.state = SOD
        elif cw & 0x86 == 0x02:  # quick stop: 11 from Operation enabled, 7 / 10 otherwise
            self.state = QSA if s in (OE, QSA) else SOD
        elif cw & 0x87 == 0x06:  # shutdown: 2, 6, 8
            if s in (SOD, SO, OE):
                self.state = RTSO
        elif cw & 0x8F == 0x07:  # switch on: 3, 5
            if s in (RTSO, OE):
                self.state = SO
        elif cw & 0x8F == 0x0F:  # enable operation: 3 + 4, 4, 16 (0x605A = 6)
            if s in (RTSO, SO, QSA):
                self.state = OE

    def statusword(self):
        sw = STATUS[self.state]
        if self.state == OE and self.raw(0x6060) in (8, 9, 10):
            sw |= 0x1000  # cyclic synchronous modes: drive follows the command value
        return sw


def run(a):
    net = canopen.Network()
    net.connect(interface="socketcan", channel=a.iface)
    drives = [Drive(net, int(n), a.rated_torque_mnm, a.hb_after_reply) for n in a.nodes.split(",")]

    def on_sync(can_id, data, timestamp):
        for d in drives:
            d.on_sync()
    net.subscribe(0x080, on_sync)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    print(f"canopen LocalNode drives {a.nodes} on {a.iface}: up", flush=True)
    stop.wait(a.duration)
    for d in drives:
        with d.lock:
            print(f"node {d.id}: state {d.state}, NMT {d.node.nmt.state}, position {d.pos:.0f} counts, "
                  f"velocity {d.vel:.0f} counts/s, {d.stats}; stored: 0x1016:01 = 0x{d.raw(0x1016, 1):08X}, "
                  f"0x6007 = {d.raw(0x6007)}, 0x60C2 = {d.raw(0x60C2, 1)}, {d.raw(0x60C2, 2)}, "
                  f"0x1006 = {d.raw(0x1006)} us, 0x1017 = {d.raw(0x1017)} ms", flush=True)
    net.disconnect()
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sp = ap.add_subparsers(dest="cmd", required=True)
    r = sp.add_parser("run")
    r.add_argument("--iface", default="vcan0")
    r.add_argument("--nodes", default="1,2")
    r.add_argument("--rated-torque-mnm", type=int, default=10000)
    r.add_argument("--duration", type=float, default=60)
    r.add_argument("--hb-after-reply", action="store_true",
                   help="start the heartbeat after the SDO response to 0x1017, not before it (LocalNode)")
    a = ap.parse_args()
    return run(a)


if __name__ == "__main__":
    sys.exit(main())
