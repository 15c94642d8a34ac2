"""wmr-logtool: summary and plots of an LCM log of the wmr controller.

Reads an LCM event log - lcm-logger's output or the controller's own
`file://` log (firmware/src/log) - decodes every message of the wmr channels
with the Python types that the build generates from lcmtypes/ (lcm-gen -p),
prints the run's summary (message counts and rates per channel, final pose and
its error against the goal, peak torques, saturations, ring drops, loop
latency, bus counters) and writes plots: velocity reference vs tracked,
torques with the limits, path reference vs tracked. docs/logging.md.
"""

import argparse
import glob
import importlib
import json
import math
import os
import sys

CHANNEL_TYPES = {
    "WMR_STATE": "loop_state_t",
    "WMR_REFERENCE": "reference_t",
    "WMR_TORQUES": "torques_t",
    "WMR_SCALER": "scaler_t",
    "WMR_DRIVES": "drives_t",
    "WMR_STATS": "stats_t",
}
FAST = ("WMR_STATE", "WMR_REFERENCE", "WMR_TORQUES", "WMR_SCALER")
SLOW = ("WMR_DRIVES", "WMR_STATS")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
# wmr_tools: beside this file when installed (/usr/lib/wmr), tools/python in the source tree
if os.path.isfile(os.path.join(ROOT, "tools", "python", "wmr_tools.py")):
    sys.path.insert(0, os.path.join(ROOT, "tools", "python"))
import wmr_tools  # noqa: E402


def find_types_dir(explicit):
    """Directory holding the generated package `wmr` (build/<dir>/lcmtypes/python)."""
    if explicit:
        cands = [explicit]
    elif os.environ.get("WMR_LCM_PYTHON_DIR"):
        cands = [os.environ["WMR_LCM_PYTHON_DIR"]]
    else:
        cands = sorted(glob.glob(os.path.join(ROOT, "build", "*", "lcmtypes", "python")),
                       key=lambda d: os.path.getmtime(os.path.join(d, "wmr", "__init__.py"))
                       if os.path.exists(os.path.join(d, "wmr", "__init__.py")) else 0, reverse=True)
    for d in cands:
        if os.path.isfile(os.path.join(d, "wmr", "__init__.py")):
            return d
    sys.exit("wmr-logtool: no generated Python types (wmr/__init__.py) in %s; build the target "
             "wmr_lcmtypes_python or pass --types DIR" % (", ".join(cands) or "build/*/lcmtypes/python"))


def load_types(types_dir):
    sys.path.insert(0, types_dir)
    mod = importlib.import_module("wmr")
    return {ch: getattr(importlib.import_module("wmr." + t), t) for ch, t in CHANNEL_TYPES.items()}, mod


def read_events_builtin(path):
    """The LCM event log read by wmr_tools, for when the Python lcm module is
    missing. Stops at a truncated tail (a killed writer)."""
    for ev in wmr_tools.read_lcm_log(path):
        yield ev.channel, ev.utime, ev.data


def read_events(path):
    try:
        import lcm  # PyPI lcm in .venv (tools/bootstrap)
    except ImportError:
        return "builtin", read_events_builtin(path)

    def gen():
        log = lcm.EventLog(path, "r")
        for ev in log:
            yield ev.channel, ev.timestamp, ev.data
        log.close()
    return "lcm.EventLog", gen()


def decode_log(path, types):
    """-> (reader, {channel: [msg, ...]}, counts, undecodable, other_channels)"""
    reader, events = read_events(path)
    msgs = {ch: [] for ch in CHANNEL_TYPES}
    counts = {}
    undecodable = {}
    other = {}
    for ch, _utime, data in events:
        counts[ch] = counts.get(ch, 0) + 1
        t = types.get(ch)
        if t is None:
            other[ch] = other.get(ch, 0) + 1
            continue
        try:
            m = t.decode(data)
            # lcm-gen 1.3.1 decodes boolean arrays to a one-shot `map`: make it a list
            for k in getattr(m, "__slots__", ()):
                v = getattr(m, k)
                if isinstance(v, map):
                    setattr(m, k, list(v))
            msgs[ch].append(m)
        except Exception:  # fingerprint mismatch, truncation: counted, never fatal
            undecodable[ch] = undecodable.get(ch, 0) + 1
    return reader, msgs, counts, undecodable, other


def wrap_pi(a):
    return math.atan2(math.sin(a), math.cos(a))


def summarise(msgs, counts, undecodable, other, goal=None, cfg_rates=None):
    st, ref, tq, sc, dr, stats = (msgs[c] for c in ("WMR_STATE", "WMR_REFERENCE", "WMR_TORQUES",
                                                    "WMR_SCALER", "WMR_DRIVES", "WMR_STATS"))
    if not st:
        raise SystemExit("wmr-logtool: no decodable WMR_STATE message in the log")
    loop_rate = stats[-1].loop_rate_hz if stats else None
    s = {}
    s["messages"] = {ch: counts.get(ch, 0) for ch in CHANNEL_TYPES}
    s["undecodable"] = sum(undecodable.values())
    s["other_channels"] = other
    # rate of each channel in controller time: (n - 1) intervals over the cycles
    # spanned, without the closing message (the final record, published at
    # close when it was not already the first of its decimation bucket)
    rates = {}
    for ch in CHANNEL_TYPES:
        cyc = [int(m.cycle) for m in msgs[ch]]
        if len(cyc) >= 3 and loop_rate:
            diffs = sorted(b - a for a, b in zip(cyc, cyc[1:]))
            div = max(1, diffs[len(diffs) // 2])
            if cyc[-1] // div == cyc[-2] // div:
                cyc = cyc[:-1]
        if len(cyc) >= 2 and loop_rate and cyc[-1] > cyc[0]:
            rates[ch] = (len(cyc) - 1) * loop_rate / float(cyc[-1] - cyc[0])
    s["rate_hz"] = rates
    s["loop_rate_hz"] = loop_rate
    last = st[-1]
    s["cycles"] = int(last.cycle)  # the step's count: wmr_step calls since init (the first is 1)
    s["first_cycle"] = int(st[0].cycle)
    s["controller_time_s"] = last.t_s
    s["run_state"] = last.run_state_name
    s["fault"] = last.fault_name
    s["final_pose_f_x_m"] = last.pose_f_x_m
    s["final_pose_f_y_m"] = last.pose_f_y_m
    s["final_pose_f_theta_rad"] = last.pose_f_theta_rad
    s["final_pose_f"] = [last.pose_f_x_m, last.pose_f_y_m, last.pose_f_theta_rad]
    if goal is None and ref:
        goal = (ref[-1].pose_f_x_m, ref[-1].pose_f_y_m, ref[-1].pose_f_theta_rad)
        s["goal_source"] = "final reference pose"
    elif goal is not None:
        s["goal_source"] = "--goal"
    if goal is not None:
        s["goal_pose_f"] = list(goal)
        s["final_position_error_m"] = math.hypot(last.pose_f_x_m - goal[0], last.pose_f_y_m - goal[1])
        s["final_heading_error_rad"] = wrap_pi(last.pose_f_theta_rad - goal[2])
    if ref:
        s["max_point_error_m"] = max(r.error_point_m for r in ref)
    if tq:
        # exact: the logger's running peaks over every record (not only the published ones)
        s["peak_command_nm"] = list(tq[-1].peak_command_nm)
        s["peak_demand_nm"] = list(tq[-1].peak_demand_nm)
        s["max_abs_torque_nm"] = max(s["peak_command_nm"])
        s["peak_feedforward_nm"] = [max(abs(m.feedforward_nm[i]) for m in tq) for i in range(2)]
        s["tau_max_nm"] = tq[-1].tau_max_nm
        s["tau_min_nm"] = tq[-1].tau_min_nm
        s["saturated_cycles"] = int(tq[-1].saturated_cycles)
        s["saturated_messages"] = sum(1 for m in tq if m.saturated[0] or m.saturated[1])
    if sc:
        s["scaling_mode"] = sc[-1].mode_name
        s["min_eta"] = min(m.eta for m in sc)
        s["min_margin_nm"] = min(m.margin_nm for m in sc)
    if stats:
        x = stats[-1]
        s["loop_overruns"] = int(x.loop_overruns)
        s["wake_latency_min_ns"] = int(x.wake_latency_min_ns)
        s["wake_latency_mean_ns"] = float(x.wake_latency_mean_ns)
        s["wake_latency_max_ns"] = int(x.wake_latency_max_ns)
        s["ring_drops"] = int(x.ring_drops)
        s["ring_pushed"] = int(x.ring_pushed)
        s["ring_high_water"] = int(x.ring_high_water)
        s["ring_capacity"] = int(x.ring_capacity)
        s["publish_errors"] = int(x.publish_errors)
        s["bus"] = {k: int(getattr(x, "bus_" + k)) for k in
                    ("tx_frames", "rx_frames", "tx_enobufs", "rx_deadline_misses", "error_frames",
                     "unknown_frames")}
    if dr:
        s["drive_states"] = list(dr[-1].cia402_state_name)
        s["drive_fault_flags"] = int(dr[-1].fault_flags)
    if cfg_rates is not None:
        fast, slow = cfg_rates
        s["configured_rate_hz"] = {ch: (fast if ch in FAST else slow) for ch in CHANNEL_TYPES}
    return s


def print_summary(s, out=sys.stdout):
    w = out.write
    w("messages per channel:\n")
    for ch in CHANNEL_TYPES:
        r = s["rate_hz"].get(ch)
        w("  %-14s %7d  %s\n" % (ch, s["messages"][ch], ("%.3f Hz" % r) if r is not None else "-"))
    w("  undecodable    %7d\n" % s["undecodable"])
    for ch, n in sorted(s["other_channels"].items()):
        w("  (other) %-8s %5d\n" % (ch, n))
    w("cycles %d (logged from %d), controller time %.3f s, run state %s, fault %s\n"
      % (s["cycles"], s["first_cycle"], s["controller_time_s"], s["run_state"], s["fault"]))
    w("final pose in F: x %.6f m  y %.6f m  theta %.6f rad\n"
      % (s["final_pose_f_x_m"], s["final_pose_f_y_m"], s["final_pose_f_theta_rad"]))
    if "goal_pose_f" in s:
        w("goal (%s): x %.6f m  y %.6f m  theta %.6f rad; error %.6f m, %.6f rad\n"
          % (s["goal_source"], s["goal_pose_f"][0], s["goal_pose_f"][1], s["goal_pose_f"][2],
             s["final_position_error_m"], s["final_heading_error_rad"]))
    if "max_point_error_m" in s:
        w("max controlled-point error %.6f m\n" % s["max_point_error_m"])
    if "peak_command_nm" in s:
        w("peak |torque| [N m] command %.3f / %.3f, demand %.3f / %.3f (right / left), limits [%g, %g]\n"
          % (s["peak_command_nm"][0], s["peak_command_nm"][1], s["peak_demand_nm"][0],
             s["peak_demand_nm"][1], s["tau_min_nm"], s["tau_max_nm"]))
        w("saturated cycles %d (%d logged messages with a clipped wheel)\n"
          % (s["saturated_cycles"], s["saturated_messages"]))
    if "scaling_mode" in s:
        w("scaler %s: min eta %.4f, min margin %.3f N m\n" % (s["scaling_mode"], s["min_eta"], s["min_margin_nm"]))
    if "loop_overruns" in s:
        w("loop: overruns %d, wake-up latency min %d ns mean %.1f ns max %d ns\n"
          % (s["loop_overruns"], s["wake_latency_min_ns"], s["wake_latency_mean_ns"], s["wake_latency_max_ns"]))
        w("logger ring: %d pushed, %d dropped, high water %d of %d, publish errors %d\n"
          % (s["ring_pushed"], s["ring_drops"], s["ring_high_water"], s["ring_capacity"], s["publish_errors"]))
        w("bus: %s\n" % ", ".join("%s %d" % kv for kv in s["bus"].items()))
    if "drive_states" in s:
        w("drives: %s; fault flags 0x%x\n" % (" / ".join(s["drive_states"]), s["drive_fault_flags"]))


def write_plots(msgs, outdir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    os.makedirs(outdir, exist_ok=True)
    st, ref, tq = msgs["WMR_STATE"], msgs["WMR_REFERENCE"], msgs["WMR_TORQUES"]
    written = []

    fig, ax = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    ax[0].plot([m.t_s for m in ref], [m.speed_b_y_m_s for m in ref], "k--", label="reference")
    ax[0].plot([m.t_s for m in st], [m.speed_b_y_m_s for m in st], "b", label="tracked (estimate)")
    ax[0].set_ylabel("forward speed [m/s]")
    ax[1].plot([m.t_s for m in ref], [m.yaw_rate_rad_s for m in ref], "k--", label="reference")
    ax[1].plot([m.t_s for m in st], [m.yaw_rate_rad_s for m in st], "b", label="tracked (estimate)")
    ax[1].set_ylabel("yaw rate [rad/s]")
    for i, (c, name) in enumerate((("r", "right"), ("g", "left"))):
        ax[2].plot([m.t_s for m in ref], [m.wheel_speed_rad_s[i] for m in ref], c + "--", label=name + " reference")
        ax[2].plot([m.t_s for m in st], [m.wheel_speed_rad_s[i] for m in st], c, label=name + " tracked")
    ax[2].set_ylabel("wheel speed [rad/s]")
    ax[2].set_xlabel("controller time [s]")
    for a in ax:
        a.grid(True)
        a.legend(loc="best", fontsize=8)
    fig.suptitle("Velocity: reference vs tracked")
    fig.tight_layout()
    p = os.path.join(outdir, "velocity.png")
    fig.savefig(p, dpi=100)
    plt.close(fig)
    written.append(p)

    if tq:
        fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
        t = [m.t_s for m in tq]
        for i, name in enumerate(("right (0)", "left (1)")):
            ax[i].plot(t, [m.demand_nm[i] for m in tq], color="0.6", label="demand (ff + fb)")
            ax[i].plot(t, [m.feedforward_nm[i] for m in tq], "g", lw=0.8, label="feed-forward")
            ax[i].plot(t, [m.command_nm[i] for m in tq], "b", label="command (saturated)")
            sat = [(m.t_s, m.command_nm[i]) for m in tq if m.saturated[i]]
            if sat:
                ax[i].plot([a for a, _ in sat], [b for _, b in sat], "rx", ms=4, label="saturated")
            ax[i].axhline(tq[-1].tau_max_nm, color="r", ls="--", label="tau_max / tau_min")
            ax[i].axhline(tq[-1].tau_min_nm, color="r", ls="--")
            ax[i].set_ylabel("motor torque %s [N m]" % name)
            ax[i].grid(True)
            ax[i].legend(loc="best", fontsize=8)
        ax[1].set_xlabel("controller time [s]")
        fig.suptitle("Drive torques and limits")
        fig.tight_layout()
        p = os.path.join(outdir, "torques.png")
        fig.savefig(p, dpi=100)
        plt.close(fig)
        written.append(p)

    fig, ax = plt.subplots(figsize=(8, 8))
    ax.plot([m.pose_f_x_m for m in ref], [m.pose_f_y_m for m in ref], "k--", label="reference body path")
    ax.plot([m.pose_f_x_m for m in st], [m.pose_f_y_m for m in st], "b", label="tracked body path")
    ax.plot([m.point_f_x_m for m in ref], [m.point_f_y_m for m in ref], "--", color="0.5",
            label="reference controlled point")
    ax.plot([m.point_f_x_m for m in st], [m.point_f_y_m for m in st], "c", label="tracked controlled point")
    ax.plot([st[0].pose_f_x_m], [st[0].pose_f_y_m], "go", label="start")
    ax.plot([st[-1].pose_f_x_m], [st[-1].pose_f_y_m], "rs", label="end")
    ax.set_xlabel("x in F [m]")
    ax.set_ylabel("y in F [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Path: reference vs tracked")
    fig.tight_layout()
    p = os.path.join(outdir, "path.png")
    fig.savefig(p, dpi=100)
    plt.close(fig)
    written.append(p)
    return written


def parse_goal(text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise argparse.ArgumentTypeError("--goal '%s': expected X_M,Y_M,THETA_RAD" % text)
    return tuple(v)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="wmr-logtool", description=__doc__.split("\n\n")[0])
    ap.add_argument("log", help="LCM event log (lcm-logger output or the controller's file:// log)")
    ap.add_argument("--types", help="directory with the generated package wmr (default: newest "
                    "build/*/lcmtypes/python, or $WMR_LCM_PYTHON_DIR)")
    ap.add_argument("--plots", metavar="DIR", help="write velocity.png, torques.png, path.png here")
    ap.add_argument("--json", metavar="FILE", help="write the summary as JSON ('-' for stdout)")
    ap.add_argument("--goal", type=parse_goal, help="goal pose X_M,Y_M,THETA_RAD (default: final reference pose)")
    ap.add_argument("--quiet", action="store_true", help="no text summary")
    a = ap.parse_args(argv)
    if not os.path.isfile(a.log):
        sys.exit("wmr-logtool: %s: no such file" % a.log)
    types, _ = load_types(find_types_dir(a.types))
    reader, msgs, counts, undecodable, other = decode_log(a.log, types)
    s = summarise(msgs, counts, undecodable, other, goal=a.goal)
    s["log"] = os.path.abspath(a.log)
    s["reader"] = reader
    if not a.quiet:
        print("log %s (read with %s)" % (a.log, reader))
        print_summary(s)
    if a.plots:
        for p in write_plots(msgs, a.plots):
            if not a.quiet:
                print("plot: %s" % p)
    if a.json:
        text = json.dumps(s, indent=1, sort_keys=True)
        if a.json == "-":
            print(text)
        else:
            with open(a.json, "w") as f:
                f.write(text + "\n")
    return 1 if s["undecodable"] else 0


if __name__ == "__main__":
    sys.exit(main())
