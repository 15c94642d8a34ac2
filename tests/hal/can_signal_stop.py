#!/usr/bin/env python3
"""A catchable signal stops the drives, measured on the bus (vcan case
213_can_signal_stop; docs/control.md, "Signals and exit status").

  can_signal_stop.py signal IFACE PID SIGNAL
      puts the marker frame on IFACE, sends SIGNAL (HUP, INT, QUIT, TERM) to
      PID and, once kill() has returned, a second marker: the candump log
      shows when the signal was sent, between the two. It runs at SCHED_FIFO
      (where allowed) for those three calls, so that nothing on its CPU runs
      between them (the guest's two vCPUs are shared by four busy processes).

That is what acts (the script). What judges is here as functions, which
tests/hal/test_signal_stop_log.py asserts under pytest (case 213 runs it once
for the four runs: --signal-run LOG,SIGNAL,LCM_LOG,SUMMARY_JSON per run,
--types-dir, --nodes):
  markers(frames, sig, out): the two markers in a candump -L log;
  judge_drive(frames, t_sig, n, out): drive n, from the log alone (below);
  lcm_log_end(path, types_dir, out): the controller's own LCM log (--lcm
      file://...) read back: its last WMR_STATE and WMR_TORQUES records must
      be the stop cycle (fault QUICK_STOP, quick stop asked, zero torque
      command); summary_line(summary): the summary's stop_signal and
      stop_log_cycle, for the reader.
Each puts its lines into out (wmr_tools.Findings: printed, with whether
they hold).

The marker: id 0x6F0, DLC 2, data the signal number and 0 (before kill())
or 1 (after it). 0x6F0 lies in
0x680..0x6FF, which CiA 301's predefined connection set leaves unused; no node
here sends or listens to it (the master's receive filter passes only its own
ids, docs/can.md).

Judged per drive n from T_sig, the timestamp of the second marker (the signal
is pending on the controller by then; the gap to the first is printed):
  - before: the controller was driving it (last RPDO1 controlword 0x0F with a
    nonzero torque, last TPDO1 Operation enabled);
  - zero target torque in the next cycle: at most one RPDO1 with a nonzero
    torque after T_sig (the cycle already in flight when the signal came),
    then the first RPDO1 with torque 0 is controlword 0x02 (quick stop), and
    every later RPDO1 has torque 0 and never controlword 0x0F;
  - then disabled: a later RPDO1 with controlword 0x00 (disable voltage);
  - the drive reports it: a TPDO1 after the quick stop RPDO1 in Quick stop
    active, Switch on disabled or Fault (when the stop sent a SYNC after it).
Prints per drive the SYNCs and ms from the marker to the zero-torque RPDO1.
"""
import os
import signal
import socket
import struct
import sys

# tools/python from this file's path: the source tree, also in the vcan guest (docs/architecture.md)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools", "python"))
from wmr_tools import pack_can_frame  # noqa: E402

MARKER_ID = 0x6F0


def send_signal(iface, pid, sig):
    signum = getattr(signal, "SIG" + sig)
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((iface,))
    before = pack_can_frame(MARKER_ID, bytes([signum, 0]))
    after = pack_can_frame(MARKER_ID, bytes([signum, 1]))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
        fifo = "SCHED_FIFO 50"
    except OSError as e:
        fifo = "not SCHED_FIFO: %s" % e.strerror
    s.send(before)
    os.kill(pid, signum)
    s.send(after)
    if fifo.startswith("SCHED"):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    print("signal: marker 0x%03X#%02X00 on %s, SIG%s to %d, marker 0x%03X#%02X01 (%s)"
          % (MARKER_ID, signum, iface, sig, pid, MARKER_ID, signum, fifo))
    return 0


def markers(frames, sig, out):
    """(t_m0, t_sig): the stamps of the two marker frames of SIG<sig>, or None when there are not one of each."""
    signum = getattr(signal, "SIG" + sig)
    m0 = [t for t, i, d in frames if i == MARKER_ID and d == bytes([signum, 0])]
    m1 = [t for t, i, d in frames if i == MARKER_ID and d == bytes([signum, 1])]
    if len(m0) != 1 or len(m1) != 1:
        out.add(False, "FAIL: %d + %d marker frames 0x%03X#%02X00 / 01 in the log, expected 1 each"
                % (len(m0), len(m1), MARKER_ID, signum))
        return None
    out.add(True, "marker: SIG%s sent between %.6f and %.6f (%.3f ms)" % (sig, m0[0], m1[0], 1e3 * (m1[0] - m0[0])))
    return m0[0], m1[0]


def between_markers(frames, t_m0, t_sig, n, out):
    """Drive n's RPDO1s between the two markers (not counted), for the reader."""
    early = sum(1 for t, i, d in frames if i == 0x200 + n and len(d) == 4 and t_m0 <= t < t_sig)
    if early:
        out.add(True, "drive %d: %d RPDO1 between the two markers (not counted)" % (n, early))


def judge_drive(frames, t_sig, n, out):
    """Drive n after the signal (the module's doc), into out; its verdict."""
    rpdo = [(t, struct.unpack("<Hh", d)) for t, i, d in frames if i == 0x200 + n and len(d) == 4]
    tp1 = [(t, struct.unpack("<H", d[:2])[0]) for t, i, d in frames if i == 0x180 + n and len(d) == 6]
    syncs = [t for t, i, d in frames if i == 0x080 and not d]
    before = [x for x in rpdo if x[0] < t_sig]
    after = [x for x in rpdo if x[0] >= t_sig]
    sw_before = [sw for t, sw in tp1 if t < t_sig]
    if not before or not sw_before:
        return out.add(False, "drive %d: FAIL no RPDO1/TPDO1 before the signal" % n)
    cw0, tq0 = before[-1][1]
    if cw0 != 0x0F or tq0 == 0 or (sw_before[-1] & 0x6F) != 0x27:
        return out.add(False, "drive %d: FAIL not driven at the signal: controlword 0x%02X, torque %d per mille, "
                       "statusword 0x%04X" % (n, cw0, tq0, sw_before[-1]))
    k = next((j for j, (t, (cw, tq)) in enumerate(after) if tq == 0), None)
    if k is None:
        return out.add(False, "drive %d: FAIL no RPDO1 with zero torque after the signal (%d RPDO1 after it)"
                       % (n, len(after)))
    t_zero, (cw_zero, _) = after[k]
    n_sync = sum(1 for t in syncs if t_sig < t <= t_zero)
    in_flight = k
    out.add(in_flight <= 1, "drive %d: torque %d -> 0 per mille in the RPDO1 %.2f ms after the marker, %d SYNC(s) "
            "later; %d RPDO1 with torque after the marker (bound 1: the cycle in flight) %s"
            % (n, tq0, 1e3 * (t_zero - t_sig), n_sync, in_flight, "ok" if in_flight <= 1 else "FAIL"))
    if cw_zero != 0x02:
        out.add(False, "drive %d: FAIL the first zero-torque RPDO1 has controlword 0x%02X, not 0x02 (quick stop)"
                % (n, cw_zero))
    rest = after[k:]
    bad = [(t, cw, tq) for t, (cw, tq) in rest if tq != 0 or cw == 0x0F]
    if bad:
        out.add(False, "drive %d: FAIL after the zero torque: controlword 0x%02X torque %d %.2f ms after the marker"
                % (n, bad[0][1], bad[0][2], 1e3 * (bad[0][0] - t_sig)))
    dis = next((t for t, (cw, tq) in rest if cw == 0x00), None)
    cws = []
    for t, (cw, tq) in rest:
        if not cws or cws[-1] != cw:
            cws.append(cw)
    if dis is None:
        out.add(False, "drive %d: FAIL no controlword 0x00 (disable voltage) after the quick stop; controlwords %s"
                % (n, " ".join("0x%02X" % c for c in cws)))
    sw_after = [(t, sw) for t, sw in tp1 if t > t_zero]
    stopped = next(((t, sw) for t, sw in sw_after if (sw & 0x6F) == 0x07 or (sw & 0x4F) in (0x40, 0x08)), None)
    if sw_after and stopped is None:
        out.add(False, "drive %d: FAIL its TPDO1s after the quick stop never show Quick stop active / disabled / "
                "fault: %s" % (n, " ".join("0x%04X" % sw for t, sw in sw_after[:5])))
    out.add(True, "drive %d: controlwords after the marker %s; disable voltage %s; drive reports %s"
          % (n, " -> ".join("0x%02X" % c for c in cws),
             "%.2f ms after the marker" % (1e3 * (dis - t_sig)) if dis is not None else "never",
             "statusword 0x%04X %.2f ms after the marker" % (stopped[1], 1e3 * (stopped[0] - t_sig))
             if stopped else "nothing (no SYNC after the quick stop)"))
    return out.holds()


def lcm_log_end(path, types_dir, out):
    """The controller's own LCM log ends with the stop cycle (the module's doc), into out; its verdict."""
    sys.path.insert(0, types_dir)
    import lcm  # PyPI lcm (.venv, tools/python-requirements.txt)
    from wmr.loop_state_t import loop_state_t
    from wmr.torques_t import torques_t
    state = torques = None
    n = 0
    log = lcm.EventLog(path, "r")
    for ev in log:
        n += 1
        if ev.channel == "WMR_STATE":
            state = loop_state_t.decode(ev.data)
        elif ev.channel == "WMR_TORQUES":
            torques = torques_t.decode(ev.data)
    log.close()
    if state is None or torques is None:
        return out.add(False, "FAIL: %s (%d events) has no WMR_STATE or WMR_TORQUES record" % (path, n))
    cmd = list(torques.command_nm)
    ok = state.fault_name == "QUICK_STOP" and torques.quick_stop and all(x == 0.0 for x in cmd) and \
        state.cycle == torques.cycle
    return out.add(ok, "lcm log: %d events; last WMR_STATE cycle %d %s %s; last WMR_TORQUES cycle %d quick_stop %d "
                   "command %s N m %s" % (n, state.cycle, state.run_state_name, state.fault_name, torques.cycle,
                                          int(bool(torques.quick_stop)), cmd, "ok" if ok else "FAIL"))


def summary_line(summary):
    """The summary's stop_signal, stop_log_cycle and fault (the controller's word, for the reader)."""
    import json
    with open(summary) as f:
        sj = json.load(f)
    return "summary (the controller's word): stop_signal %s, stop_log_cycle %s, fault %s" % (
        sj.get("stop_signal"), sj.get("stop_log_cycle"), sj.get("fault"))


def main(argv):
    if len(argv) == 5 and argv[1] == "signal":
        return send_signal(argv[2], int(argv[3]), argv[4])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
