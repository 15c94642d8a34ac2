#!/usr/bin/env python3
"""The drives' reaction to a dead or hung controller, or to a cut bus,
measured on the bus (vcan cases 211_can_controller_killed, 212_can_bus_cut,
tools/fault-campaign; docs/can.md, "Master heartbeat").

  can_controller_loss.py probe IFACE PID SIGNAL SECONDS NODE...
      sends SIGNAL (KILL, STOP) to PID, or with SIGNAL CUT:CTL_IFACE deletes
      the two can-gw rules between CTL_IFACE and IFACE (cangw -D, both ways:
      the bus is cut; PID is not signalled), then for SECONDS on IFACE: a
      SYNC every 1 ms, each followed by an SDO upload of 0x6077 (torque
      actual) of every NODE. The controller's SYNC is gone, and the drives'
      TPDOs are synchronous: this SYNC of a bus observer is what lets the log
      show their statusword; it is not the controller's heartbeat (0x77F),
      which the drives watch.

The judge of a candump -L log, from it alone: judge_log() (the parts,
which tests/hal/test_controller_loss_log.py asserts under pytest: the cases
run it with --candump-log LOG --consumer-ms MS --nodes N,N [--resumed]
[--rest-below-counts-s COUNTS_S]) and judge_frames() (the whole verdict,
tools/fault-campaign). resumed: the stopped controller was continued
(SIGCONT) after the probe; what it sent then must not drive again.
rest_below: the plant must also come to rest (below).

Judged per drive n, from the controller's last frame T_last (the last of its
ids before the probe's first 0x6077 upload; the probe never sends 0x77F or an
RPDO1):
  - before: the controller was driving it (TPDO1 Operation enabled, RPDO1
    0x0F with a torque), and it keeps doing so until the consumer time;
  - EMCY 0x8130 with error register bit 4 (communication), not earlier than
    CONSUMER_MS after the controller's last heartbeat (2 ms of stamp jitter);
  - the first TPDO1 that has left Operation enabled, and every later one,
    within CONSUMER_MS + 2 SYNC periods of T_last (the SYNC period: the
    longest gap between the probe's SYNCs, or the drive's own longest
    silence up to 250 ms, at least 1 ms: the guest's stalls of either
    process count, a relaxation for emulation only);
  - torque actual (0x6077) no longer drives: 0, or braking against TPDO2's
    velocity (the simulated quick stop), within the same bound;
  - --resumed: the controller does send again after the probe, never
    controlword 0x0F (enable operation) nor a torque that a SYNC could apply
    (one computed before the stop, sent after it and replaced by a quick stop
    before the next SYNC, is reported, not failed), and no TPDO1 is
    Operation enabled again;
  - --rest-below COUNTS_S: the plant comes to rest: the mean of the last
    REST_MEAN_N TPDO2s (velocity actual 0x606C) below COUNTS_S in magnitude,
    and every later one, within
    REST_BASE_SYNCS + v_max / REST_DECEL_COUNTS_S2 of the probe's SYNCs
    (plant time in lock-step: 1 ms each) after the TPDO1 that left Operation
    enabled, v_max the largest |velocity actual| of the drives then (one
    body: the wheels come to rest together).
"""
import os
import signal
import subprocess
import socket
import struct
import sys
import time

# tools/python from this file's path: the source tree, also in the vcan guest (docs/architecture.md)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                                "tools", "python"))
from wmr_tools import Findings, pack_can_frame, parse_candump  # noqa: E402

MAX_DRIVE_STALL_S = 0.25  # the longest stall of the simulated drive counted as emulation (docs/vcan.md)
# The plant at rest, in the probe's SYNCs (1 ms of plant time each in
# lock-step) after the drive's reaction: REST_BASE_SYNCS plus the fastest
# wheel's speed at the reaction over REST_DECEL_COUNTS_S2. The simulated quick
# stop brakes at up to the rated torque, about 3.6 m/s^2 for the Table 1 robot
# (docs/can.md): 200 000 counts/s^2 of motor speed is 3.5 m/s^2 at the wheel
# (R 0.18 m, gear 4, 16384 counts per revolution); then a velocity loop
# decays with a ~60 ms time constant, which 500 SYNCs cover. The speed at the
# reaction is what the last torque made of it during the consumer time (2 s
# in the guest: up to 5 m/s in the campaign's plan, ~0.5 m/s in 211's).
REST_BASE_SYNCS = 500
REST_MEAN_N = 20  # velocity actual averaged over this many TPDO2s (20 ms) for "at rest"
REST_DECEL_COUNTS_S2 = 200000.0


def gw_rule(src, dst):
    return ["-s", src, "-d", dst, "-e"]


def cut(ctl_iface, iface):
    """Deletes the can-gw rules both ways (tests/vcan/cases/212_can_bus_cut.sh adds them)."""
    for src, dst in ((ctl_iface, iface), (iface, ctl_iface)):
        r = subprocess.run(["cangw", "-D"] + gw_rule(src, dst), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
        if r.returncode != 0:
            raise RuntimeError("cangw -D %s: %s" % (" ".join(gw_rule(src, dst)), r.stdout.strip()))


def probe(iface, pid, sig, seconds, nodes):
    s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((iface,))
    s.setblocking(False)
    sync = pack_can_frame(0x080, b"")
    uploads = [pack_can_frame(0x600 + n, bytes([0x40, 0x77, 0x60, 0, 0, 0, 0, 0])) for n in nodes]
    if sig.startswith("CUT:"):
        cut(sig[4:], iface)
    else:
        os.kill(pid, getattr(signal, "SIG" + sig))
    t0 = time.monotonic()
    nxt = t0
    sent = dropped = 0
    while True:
        now = time.monotonic()
        if now - t0 > seconds:
            break
        for f in [sync] + uploads:
            try:
                s.send(f)
                sent += 1
            except OSError:
                dropped += 1
        nxt += 0.001
        if nxt < now - 0.005:
            nxt = now  # a stall: no burst of SYNCs
        time.sleep(max(0.0, nxt - time.monotonic()))
    what = "bus cut (can-gw rules %s <-> %s deleted)" % (sig[4:], iface) if sig.startswith("CUT:") else \
        "SIG%s to %d" % (sig, pid)
    print("probe: %s, then %d frames in %.1f s (%d not sent)" % (what, sent, seconds, dropped))
    return 0


def judge_log(frames, consumer_ms, nodes, resumed, rest_below=None):
    """The judgement of a log in parts: {"log": Findings of the log as a whole (probe, heartbeat, the
    controller silent), "drive": {n: Findings}, "rest": {n: Findings} (rest_below given), "resumed":
    Findings (resumed), "fig": figures per drive}. A part that could not be judged is absent (or an
    empty Findings for a drive); "log" then says why. tests/hal/test_controller_loss_log.py asserts the
    parts, judge_frames() the whole."""
    res = {"log": Findings(), "drive": {}, "rest": {}, "fig": {}}
    out, fig = res["log"], res["fig"]
    probe_frames = [t for t, i, d in frames if i in [0x600 + n for n in nodes] and d[:4] == b"\x40\x77\x60\x00"]
    if not probe_frames:
        out.add(False, "FAIL: no probe frames in the log")
        return res
    t_probe, t_probe_end = probe_frames[0], probe_frames[-1]
    ctl_ids = {0x000, 0x080, 0x77F} | {0x200 + n for n in nodes} | {0x600 + n for n in nodes}
    before = [(t, i, d) for t, i, d in frames if t < t_probe]
    after = [(t, i, d) for t, i, d in frames if t >= t_probe]
    t_last = max(t for t, i, d in before if i in ctl_ids)
    hbs = [t for t, i, d in before if i == 0x77F]
    if not hbs:
        out.add(False, "FAIL: no controller heartbeat (0x77F) before the kill")
        return res
    t_hb = hbs[-1]
    late = [(t, i) for t, i, d in after if (i == 0x77F or i in {0x200 + n for n in nodes}) and t <= t_probe_end]
    if late:
        out.add(False, "FAIL: the controller sent 0x%03X %.3f s after the probe started"
                % (late[0][1], late[0][0] - t_probe))
    syncs = [t for t, i, d in after if i == 0x080]
    out.add(True, "controller: last frame %.6f, last heartbeat %.1f ms before it; probe from +%.1f ms, %d SYNCs"
            % (t_last, 1e3 * (t_last - t_hb), 1e3 * (t_probe - t_last), len(syncs)))
    syncs = [t for t in syncs if t <= t_probe_end]
    for n in nodes:
        fig[n] = {}
        res["drive"][n] = Findings()
        judge_drive(n, before, after, syncs, t_last, t_hb, consumer_ms, fig[n], res["drive"][n])
    if rest_below is not None:
        # the wheels stop together (one body): the fastest wheel at the reaction sets the bound
        for n in nodes:
            if "t_sw" in fig[n]:
                fig[n]["v0_counts_s"] = velocity_before(after, n, fig[n]["t_sw"])
        v_max = max([abs(f["v0_counts_s"]) for f in fig.values() if "v0_counts_s" in f] or [0])
        for n in nodes:
            if "t_sw" in fig[n]:
                res["rest"][n] = Findings()
                judge_rest(n, after, syncs, fig[n], rest_below, v_max, res["rest"][n])
    if resumed:
        res["resumed"] = Findings()
        judge_resumed([(t, i, d) for t, i, d in after if t > t_probe_end], nodes, res["resumed"])
    return res


def log_holds(res, nodes):
    """Every part of judge_log()'s judgement holds, and each drive was judged."""
    parts = [res["log"]] + list(res["drive"].values()) + list(res["rest"].values()) + \
        ([res["resumed"]] if "resumed" in res else [])
    return all(p.holds() for p in parts) and all(res["drive"].get(n) for n in nodes)


def judge_frames(frames, consumer_ms, nodes, resumed, rest_below=None):
    """(verdict, figures per drive) of a log; prints one line per check (tools/fault-campaign)."""
    res = judge_log(frames, consumer_ms, nodes, resumed, rest_below)
    ok = log_holds(res, nodes)
    print("PASS" if ok else "FAIL")
    return ok, res["fig"]


def velocity_before(after, n, t_sw):
    """Drive n's velocity actual (TPDO2) at its reaction: the last one up to t_sw."""
    vel = [(t, struct.unpack("<i", d)[0]) for t, i, d in after if i == 0x280 + n and len(d) == 4]
    v = [x for t, x in vel if t <= t_sw + 1e-6]
    return v[-1] if v else (vel[0][1] if vel else 0)


def judge_rest(n, after, syncs, fig, rest_below, v_max, out):
    """The plant at rest: drive n's velocity actual below rest_below, and stays there, within
    REST_BASE_SYNCS + v_max / REST_DECEL_COUNTS_S2 of the probe's SYNCs after its reaction (fig["t_sw"]);
    v_max the fastest wheel's speed at the reaction."""
    vel = [(t, struct.unpack("<i", d)[0]) for t, i, d in after if i == 0x280 + n and len(d) == 4]
    t_sw = fig["t_sw"]
    v0 = fig["v0_counts_s"]
    raw = [(t, v) for t, v in vel if t >= t_sw - 1e-6]
    # the mean of the last REST_MEAN_N TPDO2s: the simulator's encoder noise (the campaign's --noise default,
    # some 100 counts/s) is not motion
    later = [(t, sum(x for _, x in raw[max(0, j - REST_MEAN_N + 1):j + 1]) / len(raw[max(0, j - REST_MEAN_N + 1):j + 1]))
             for j, (t, _) in enumerate(raw)]
    k = next((j for j, (t, v) in enumerate(later) if all(abs(x) < rest_below for _, x in later[j:])), None)
    if k is None or not later:
        return out.add(False, "drive %d: FAIL the plant is not at rest by the end of the probe: velocity actual %s "
                       "counts/s at the end (mean of %d; rest below %d)"
                       % (n, "%.0f" % later[-1][1] if later else "-", REST_MEAN_N, rest_below))
    t_rest = later[k][0]
    n_syncs = sum(1 for t in syncs if t_sw + 1e-6 < t <= t_rest + 1e-6)
    fig["rest_syncs"] = n_syncs
    fig["rest_ms"] = 1e3 * (t_rest - t_sw)
    bound = REST_BASE_SYNCS + int(1e3 * v_max / REST_DECEL_COUNTS_S2)
    fig["rest_bound_syncs"] = bound
    verdict = n_syncs <= bound
    return out.add(verdict, "drive %d: at rest (|velocity actual|, mean of %d, < %d counts/s from then on, was %d at the "
                   "reaction) %d SYNCs = %d ms of plant time after it left Operation enabled (%.0f ms wall; bound %d + "
                   "fastest wheel %d / %.0f = %d SYNCs) %s"
                   % (n, REST_MEAN_N, rest_below, v0, n_syncs, n_syncs, fig["rest_ms"], REST_BASE_SYNCS, v_max,
                      REST_DECEL_COUNTS_S2 / 1e3, bound, "ok" if verdict else "FAIL"))


def superseded(frames, k, node):
    """True when frames[k], an RPDO1 to node, is followed by a quick-stop or
    disable RPDO1 (torque 0) to the same node before the next SYNC: a
    synchronous RPDO is applied at SYNC with the data received last, so it
    never reaches the drive (docs/can.md, "Master heartbeat": a stop between
    the two RPDO1s of one write())."""
    for t, i, d in frames[k + 1:]:
        if i == 0x080:
            return False
        if i == 0x200 + node and len(d) == 4:
            cw, tq = struct.unpack("<Hh", d)
            if cw != 0x0F and tq == 0:
                return True
    return False


def judge_resumed(frames, nodes, out):
    rpdo = [(k, t, i, struct.unpack("<Hh", d)) for k, (t, i, d) in enumerate(frames)
            if i in {0x200 + n for n in nodes} and len(d) == 4]
    hb = [t for t, i, d in frames if i == 0x77F]
    if not rpdo and not hb:
        return out.add(False, "resumed: FAIL the controller sent nothing after SIGCONT (nothing tested)")
    cws = sorted({cw for k, t, i, (cw, tq) in rpdo})
    driving = [(k, i, cw, tq) for k, t, i, (cw, tq) in rpdo if cw == 0x0F or tq != 0]
    stale = [x for x in driving if superseded(frames, x[0], x[1] - 0x200)]
    applied = [x for x in driving if x not in stale]
    return out.add(not applied, "resumed: the controller sent %d heartbeats and %d RPDO1 after SIGCONT, controlwords %s%s%s"
                   % (len(hb), len(rpdo), ", ".join("0x%02X" % c for c in cws) or "-",
                      "" if not stale else "; %d computed before the stop (0x%03X controlword 0x%02X torque %d), "
                      "each replaced by a quick stop before the next SYNC" % ((len(stale),) + stale[0][1:]),
                      "" if not applied else "; FAIL: 0x%03X controlword 0x%02X torque %d before a SYNC" % applied[0][1:]))


def s16(d):
    return struct.unpack("<h", d)[0]


def judge_drive(n, before, after, syncs, t_last, t_hb, consumer_ms, fig, out):
    """Drive n's reaction to the controller's loss (the module's doc), into out (Findings); its verdict."""
    rpdo = [(t, d) for t, i, d in before if i == 0x200 + n and len(d) == 4]
    tp1_before = [(t, d) for t, i, d in before if i == 0x180 + n and len(d) == 6]
    if not rpdo or not tp1_before:
        return out.add(False, "drive %d: FAIL no RPDO1/TPDO1 before the kill" % n)
    cw, tq_cmd = struct.unpack("<Hh", rpdo[-1][1])
    sw0 = struct.unpack("<H", tp1_before[-1][1][:2])[0]
    if cw != 0x0F or (sw0 & 0x6F) != 0x27 or tq_cmd == 0:
        out.add(False, "drive %d: FAIL not driven at the kill: controlword 0x%02X, torque %d per mille, statusword "
                "0x%04X" % (n, cw, tq_cmd, sw0))
    tp1 = [(t, struct.unpack("<H", d[:2])[0]) for t, i, d in after if i == 0x180 + n and len(d) == 6]
    vel = [(t, struct.unpack("<i", d)[0]) for t, i, d in after if i == 0x280 + n and len(d) == 4]
    tq = [(t, s16(d[4:6])) for t, i, d in after if i == 0x580 + n and d[:4] == b"\x4b\x77\x60\x00"]
    emcy = [(t, d) for t, i, d in after + before if i == 0x080 + n and len(d) == 8 and d[:2] == b"\x30\x81" and t > t_hb]
    left = next((k for k, (t, sw) in enumerate(tp1) if (sw & 0x6F) != 0x27), None)
    if left is None:
        return out.add(False, "drive %d: FAIL its TPDO1 never left Operation enabled (%d TPDO1 after the kill)"
                       % (n, len(tp1)))
    t_sw = tp1[left][0]
    back = [sw for t, sw in tp1[left:] if (sw & 0x6F) == 0x27]
    if back:
        out.add(False, "drive %d: FAIL Operation enabled again after leaving it" % n)
    win = [t for t in syncs if t <= t_sw + 1e-6]
    gaps = [b - a for a, b in zip(win, win[1:])]
    # A stall of the drive's own process (the simulator, under emulation)
    # counts as one of the bus observer's: the longest silence of the drive
    # between the controller's last frame and its reaction, up to
    # MAX_DRIVE_STALL_S (a drive silent for longer is judged on the SYNCs alone).
    drive_ids = {base + n for base in (0x080, 0x180, 0x280, 0x380, 0x480, 0x580, 0x700)}  # what it sends
    own = [t for t, i, d in after if i in drive_ids and t <= t_sw + 1e-6]
    own = [t_last] + own
    silence = max([0.0] + [b - a for a, b in zip(own, own[1:])])
    period = max([0.001] + gaps + ([silence] if silence <= MAX_DRIVE_STALL_S else []))
    bound = consumer_ms / 1e3 + 2 * period
    delay = t_sw - t_last
    verdict = delay <= bound
    fig.update(t_sw=t_sw, delay_ms=1e3 * delay, bound_ms=1e3 * bound)
    out.add(verdict, "drive %d: statusword 0x%04X -> 0x%04X %.1f ms after the controller's last frame (bound %.0f + 2 x "
            "%.1f = %.1f ms; longest SYNC gap %.1f ms, drive silent at most %.1f ms) %s"
            % (n, sw0, tp1[left][1], 1e3 * delay, consumer_ms, 1e3 * period, 1e3 * bound, 1e3 * max([0.0] + gaps),
               1e3 * silence, "ok" if verdict else "FAIL"))
    if not emcy:
        out.add(False, "drive %d: FAIL no EMCY 0x8130" % n)
    else:
        t_e, d = emcy[0]
        early = (t_e - t_hb) * 1e3 < consumer_ms - 2.0
        out.add(not early and d[2] & 0x10,
                "drive %d: EMCY 0x8130 register 0x%02X %.1f ms after the last heartbeat (consumer %d ms)%s%s"
                % (n, d[2], 1e3 * (t_e - t_hb), consumer_ms, " FAIL: early" if early else "",
                   "" if d[2] & 0x10 else " FAIL: no communication bit (0x10)"))
    driving = [v for t, v in tq if t < t_sw - 2 * period]
    if driving and any(v == 0 or (v > 0) != (tq_cmd > 0) for v in driving):
        out.add(False, "drive %d: FAIL torque actual left the commanded torque before the reaction: %s"
                % (n, driving[:5]))

    def velocity_at(t):
        v = [x for tv, x in vel if tv <= t + 1e-6]
        return v[-1] if v else 0

    # the drive applies the commanded torque until it reacts: then 0, or braking (against the velocity)
    stop = next(((t, v) for t, v in tq if v != tq_cmd and (v == 0 or v * velocity_at(t) < 0)), None)
    if stop is None:
        return out.add(False, "drive %d: FAIL torque actual still drives: last %s" % (n, tq[-1:]))
    d_tq = stop[0] - t_last
    verdict = d_tq <= bound
    fig["torque_ms"] = 1e3 * d_tq
    out.add(verdict, "drive %d: torque actual %d -> %d per mille (velocity %d counts/s) %.1f ms after the last frame "
            "(bound %.1f ms) %s; at the end %d per mille"
            % (n, driving[-1] if driving else tq_cmd, stop[1], velocity_at(stop[0]), 1e3 * d_tq, 1e3 * bound,
               "ok" if verdict else "FAIL", tq[-1][1]))
    return out.holds()


def main(argv):
    if len(argv) >= 6 and argv[1] == "probe":
        return probe(argv[2], int(argv[3]), argv[4], float(argv[5]), [int(x) for x in argv[6:]])
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
