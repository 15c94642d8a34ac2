"""The drives' own watches on the controller, judged from a candump -L log of
the drives' bus (tests/vcan/cases/217_can_drive_watches.sh runs
tests/hal/test_drive_watches_log.py, which calls JUDGES here, after each
run; docs/can.md, "Master heartbeat").

rpdo: the controller's RPDO1s (0x200 + n) stopped reaching the drives while
its heartbeat and SYNC went on. Each drive must send EMCY 0x8250 (RPDO
timeout, error register with the communication bit) not before WINDOW_MS
(its 0x1400:05) after the last RPDO1 it got and within WINDOW_MS + 2 SYNC
periods + SLACK_MS of it, its statusword (TPDO1) must stay in Operation
enabled until then and leave it by then, and the controller's heartbeat
(0x77F) must have gone on until the EMCY (the deadline, not the consumer,
fired).

sync: the controller's SYNCs stopped reaching the drives while its heartbeat
and RPDO1s went on. Each drive must send EMCY 0x8100 (SYNC loss) not before
WINDOW_MS after the last SYNC and within WINDOW_MS + SLACK_MS of it, before
any NMT command reached it and before any EMCY 0x8130 (the SYNC watch, not
the consumer or an NMT stop, fired). Without SYNC a drive sends no TPDO, so
its state is not on the bus: the reaction to the EMCY (0x6007) is the unit
test SimDrive.DeadMasterIsNoticedByEachWatchAtItsWindow's.

SLACK_MS is the simulator's wake-up lag under emulation (its watch runs on
the wall clock; seen: up to 70 ms). Prints one line per drive with the
measured delay beside its bound; exit 0 when every check holds, 1 otherwise.
"""
SLACK_MS = 250.0
MASTER_HEARTBEAT = 0x77F
OPERATION_ENABLED = (0x6F, 0x27)  # statusword mask, value


def emcy_of(frames, node, code):
    """Times of node's EMCY frames with that error code (8 bytes, code LE)."""
    return [t for t, i, d in frames if i == 0x080 + node and len(d) == 8 and d[0] | (d[1] << 8) == code
            and d[2] & 0x10]


def sync_period_ms(frames, before):
    ts = [t for t, i, d in frames if i == 0x080 and len(d) == 0 and t <= before]
    gaps = sorted(b - a for a, b in zip(ts, ts[1:]))
    return 1e3 * gaps[len(gaps) // 2] if gaps else 1.0


def after_last(frames, node, watched, code, what):
    """(time of the last watched frame, time of node's first EMCY code after
    it), or a reason why there is none."""
    ts = [t for t, i, d in frames if watched(i, d)]
    if not ts:
        return None, "no %s at all" % what
    emcy = [t for t in emcy_of(frames, node, code) if t > ts[-1]]
    if not emcy:
        return None, "no EMCY 0x%04X after the last %s" % (code, what)
    return (ts[-1], emcy[0]), None


def judge_rpdo(frames, window_ms, node):
    times, why = after_last(frames, node, lambda i, d: i == 0x200 + node, 0x8250, "RPDO1")
    if times is None:
        return False, why
    t_last, t_e = times
    bound_ms = window_ms + 2 * sync_period_ms(frames, t_last) + SLACK_MS
    words = [(t, d[0] | (d[1] << 8)) for t, i, d in frames if i == 0x180 + node and len(d) >= 2 and t > t_last]
    enabled = lambda w: w & OPERATION_ENABLED[0] == OPERATION_ENABLED[1]
    left = next((t for t, w in words if not enabled(w)), None)
    early = [t for t, w in words if not enabled(w) and t < t_last + window_ms / 1e3]
    hb = [t for t, i, _ in frames if i == MASTER_HEARTBEAT and t_last < t < t_e]
    delay = (t_e - t_last) * 1e3
    ok = (window_ms <= delay <= bound_ms and left is not None and (left - t_last) * 1e3 <= bound_ms
          and not early and len(hb) >= 2)
    what = ("EMCY 0x8250 %.1f ms after the last RPDO1 (window %d ms, bound %.1f ms); statusword leaves Operation "
            "enabled %s; %d controller heartbeats in between%s" % (
                delay, window_ms, bound_ms, "%.1f ms after it" % ((left - t_last) * 1e3) if left else "never",
                len(hb), "; EARLY: left before the window" if early else ""))
    return ok, what


def judge_sync(frames, window_ms, node):
    times, why = after_last(frames, node, lambda i, d: i == 0x080 and len(d) == 0, 0x8100, "SYNC")
    if times is None:
        return False, why
    t_last, t_e = times
    nmt = [t for t, i, d in frames if i == 0x000 and len(d) == 2 and d[1] in (0, node) and t_last < t < t_e]
    hb_loss = [t for t in emcy_of(frames, node, 0x8130) if t_last < t < t_e]
    rpdos = [t for t, i, _ in frames if i == 0x200 + node and t_last < t < t_e]
    delay = (t_e - t_last) * 1e3
    bound_ms = window_ms + SLACK_MS
    ok = window_ms <= delay <= bound_ms and not nmt and not hb_loss and rpdos
    what = ("EMCY 0x8100 %.1f ms after the last SYNC (window %d ms, bound %.1f ms); %d RPDO1s, %d NMT commands, "
            "%d EMCY 0x8130 in between" % (delay, window_ms, bound_ms, len(rpdos), len(nmt), len(hb_loss)))
    return ok, what


JUDGES = {"rpdo": judge_rpdo, "sync": judge_sync}  # --watch of test_drive_watches_log.py
