#!/usr/bin/env python3
"""The dependency rules of docs/architecture.md, checked on every #include.

    check_includes.py --source-dir SRC             # exit 0: every include allowed
    check_includes.py --source-dir SRC --selftest  # a wrong include in each layer is caught

Each layer is a set of files (LAYERS: globs under SRC) and the headers its
files may include: project headers by name (the headers of the layers it may
depend on, and its own), system headers by group (SYSTEM). An include that
is neither is a violation, printed as FILE:LINE: the include, the layer and
what it may include. --selftest adds, to one file of each layer in memory,
an include that layer must not have (and one it may have) and checks that
only the first is reported.
"""
import argparse
import fnmatch
import os
import re
import sys

INCLUDE = re.compile(r'^\s*#\s*include\b\s*(?:([<"])([^>"]+)[>"])?')
COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)

C_STD = {"assert.h", "ctype.h", "errno.h", "float.h", "inttypes.h", "limits.h", "math.h", "stdalign.h",
         "stdarg.h", "stdatomic.h", "stdbool.h", "stddef.h", "stdint.h", "stdio.h", "stdlib.h", "string.h",
         "time.h"}
# The pure core: the C library's arithmetic and text only (no heap, no clock, no files).
C_PURE = {"errno.h", "float.h", "limits.h", "math.h", "stdbool.h", "stddef.h", "stdint.h", "stdio.h", "string.h"}
POSIX = {"fcntl.h", "net/if.h", "poll.h", "pthread.h", "sched.h", "signal.h", "unistd.h"}
SYSTEM = {
    "c_pure": lambda h: h in C_PURE,
    "c_std": lambda h: h in C_STD,
    "cpp_std": lambda h: "/" not in h and "." not in h,  # <vector>, <cmath>
    "posix": lambda h: h in POSIX or h.startswith("sys/"),
    "linux_can": lambda h: h == "linux/can.h" or h.startswith("linux/can/"),
    "eigen": lambda h: h.startswith("Eigen/"),
    "lcm": lambda h: h.startswith("lcm/"),
    "openssl": lambda h: h.startswith("openssl/"),
    "inih": lambda h: h == "ini.h",
    "gtest": lambda h: h.startswith("gtest/"),
}

# Project headers, by the layer that owns them.
CORE_H = ["wmr/params.h", "wmr/plan.h", "wmr/odometry.h", "wmr/scaler.h", "wmr/preview.h", "wmr/rigid_model.h",
          "wmr/kinematics.h", "wmr/step.h", "wmr/plan_synth.h", "wmr/controllability.h"]
IO_H = ["wmr/config.h", "wmr/plan_file.h"]
HAL_H = ["wmr/hal.h", "wmr/canopen.h", "wmr/cia402_master.h", "wmr/hal_socketcan.h"]
LOG_H = ["wmr/log_ring.h", "wmr/log_record.h", "wmr/logger.h", "wmr_*_t.h"]
SIM_H = ["wmr/plant.hpp", "wmr/contact.hpp"]
TOPP_H = ["wmr/topp.hpp"]
JSON_H = ["wmr/json.hpp"]
SVC_H = ["wmr/auth.h", "wmr/svc_channels.h"]

# name: (files, project headers allowed, system groups allowed). The order
# of the table is docs/architecture.md's.
LAYERS = {
    "core": (["firmware/src/core/*.c"] + ["firmware/include/" + h for h in CORE_H],
             CORE_H, ["c_pure"]),
    "io": (["firmware/src/io/*.c"] + ["firmware/include/" + h for h in IO_H],
           CORE_H + IO_H, ["c_std", "posix", "inih"]),
    "log": (["firmware/src/log/*.c", "firmware/src/log/include/wmr/*.h"],
            CORE_H + ["wmr/hal.h", "wmr/canopen.h"] + LOG_H, ["c_std", "posix", "lcm"]),
    "svc": (["firmware/src/svc/*.c", "firmware/src/svc/include/wmr/*.h"], SVC_H, ["c_std", "posix", "openssl"]),
    "app": (["firmware/src/app/*.c", "firmware/src/app/*.h"],
            CORE_H + IO_H + HAL_H + LOG_H + ["cli.h", "file_guard.h", "hal_ideal.h", "loop.h", "run_marker.h"],
            ["c_std", "posix"]),
    "hal": (["hal/src/*.c", "hal/include/wmr/*.h"], ["wmr/params.h"] + HAL_H, ["c_std", "posix", "linux_can"]),
    "hal_cli": (["hal/cli/*.c"], ["wmr/params.h", "wmr/config.h"] + HAL_H, ["c_std", "posix"]),
    "sim": (["sim/src/*.cpp", "sim/include/wmr/*.hpp", "sim/cia402/*.cpp", "sim/cia402/*.hpp"],
            ["wmr/params.h", "wmr/config.h", "drive.hpp"] + SIM_H,
            ["c_std", "cpp_std", "posix", "linux_can", "eigen"]),
    "planner": (["tools/planner/src/*.cpp", "tools/planner/include/wmr/planner/*.hpp", "tools/planner/bench/*.cpp"],
                CORE_H + IO_H + TOPP_H + JSON_H + ["wmr/planner/*.hpp"], ["c_std", "cpp_std", "posix", "eigen"]),
    "topp": (["tools/topp/src/*.cpp", "tools/topp/src/*.hpp", "tools/topp/include/wmr/*.hpp"],
             TOPP_H + ["topp_paths.hpp"], ["cpp_std", "c_std"]),
    "json": (["tools/json/include/wmr/*.hpp"], [], ["cpp_std"]),
    "sil": (["tools/sil/*.cpp", "tools/sil/*.hpp"], CORE_H + IO_H + SIM_H + JSON_H + ["sil.hpp"],
            ["c_std", "cpp_std", "posix"]),
    "cmd": (["tools/cmd/*.c", "tools/cmd/*.h"], ["wmr/plan.h", "wmr/params.h"] + IO_H + SVC_H + ["wmr_*_t.h", "cmd_args.h"],
            ["c_std", "posix", "lcm"]),
}

# For --selftest: per layer, an include it must not have, and one it may.
WRONG = {
    "core": ("<unistd.h>", '"wmr/step.h"'), "io": ('"wmr/hal.h"', '"wmr/plan.h"'),
    "log": ('"wmr/plant.hpp"', '"wmr/step.h"'), "svc": ("<lcm/lcm.h>", "<openssl/hmac.h>"), "app": ('"wmr/plant.hpp"', '"wmr/hal.h"'),
    "hal": ('"wmr/step.h"', '"wmr/params.h"'), "hal_cli": ('"wmr/plant.hpp"', '"wmr/config.h"'),
    "sim": ('"wmr/kinematics.h"', '"wmr/params.h"'), "planner": ('"wmr/hal.h"', '"wmr/plan.h"'),
    "topp": ('"wmr/params.h"', "<vector>"), "json": ('"wmr/params.h"', "<string>"), "sil": ('"wmr/cia402_master.h"', '"wmr/step.h"'),
    "cmd": ('"wmr/step.h"', '"wmr/auth.h"'),
}


def layer_files(src):
    """{layer: [relative paths]}; a file is in one layer only."""
    out, seen = {}, {}
    for name, (globs, _, _) in LAYERS.items():
        files = []
        for g in globs:
            d = os.path.dirname(g)
            if not os.path.isdir(os.path.join(src, d)):
                continue
            for f in sorted(os.listdir(os.path.join(src, d))):
                rel = os.path.join(d, f)
                if fnmatch.fnmatch(rel, g) and os.path.isfile(os.path.join(src, rel)):
                    if rel in seen:
                        raise SystemExit("check_includes: %s is in layers %s and %s" % (rel, seen[rel], name))
                    seen[rel] = name
                    files.append(rel)
        out[name] = files
    return out


def allowed(layer, kind, header):
    _, project, groups = LAYERS[layer]
    if any(fnmatch.fnmatch(header, p) for p in project):
        return True
    return kind == "<" and any(SYSTEM[g](header) for g in groups)


def uncommented(text):
    """The text without comments (an include in one is not compiled), lines kept."""
    return COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), text)


def violations(layer, rel, text):
    found = []
    for n, line in enumerate(uncommented(text).splitlines(), 1):
        m = INCLUDE.match(line)
        if m and m.group(1) is None:
            found.append("%s:%d: %s: an include by macro cannot be checked" % (rel, n, line.strip()))
        elif m and not allowed(layer, m.group(1), m.group(2)):
            found.append("%s:%d: #include %s%s%s: layer %s may include %s and system headers of %s"
                         % (rel, n, m.group(1), m.group(2), ">" if m.group(1) == "<" else '"', layer,
                            " ".join(LAYERS[layer][1]), ", ".join(LAYERS[layer][2])))
    return found


def check(src):
    bad, n = [], 0
    for layer, files in layer_files(src).items():
        if not files:
            bad.append("layer %s: no files match %s (the table is out of date)" % (layer, LAYERS[layer][0]))
        for rel in files:
            with open(os.path.join(src, rel), encoding="utf-8") as f:
                bad += violations(layer, rel, f.read())
            n += 1
    for b in bad:
        print(b)
    print("check_includes: %d files in %d layers, %d violations" % (n, len(LAYERS), len(bad)))
    return 1 if bad else 0


def selftest(src):
    failed = 0
    for layer, files in layer_files(src).items():
        rel = files[0]
        with open(os.path.join(src, rel), encoding="utf-8") as f:
            text = f.read()
        wrong, right = WRONG[layer]
        got_wrong = violations(layer, rel, text + "\n#include %s\n" % wrong)
        got_right = violations(layer, rel, text + "\n#include %s\n" % right)
        ok = len(got_wrong) == 1 and not got_right
        caught = got_wrong[0].split(": layer ")[0] if got_wrong else "NOT CAUGHT"
        print("%s %-8s + #include %s: %s; + #include %s: %s" % (
            "ok  " if ok else "FAIL", layer, wrong, caught, right, "allowed" if not got_right else got_right[0]))
        failed += not ok
    # an include inside a comment is not compiled; one by macro cannot be judged
    commented = violations("core", "x.c", "/* #include <unistd.h>\n */\n// #include <pthread.h>\n")
    macro = violations("core", "x.c", "#include WMR_HEADER\n")
    for what, ok in (("commented-out includes ignored", not commented), ("include by macro caught", len(macro) == 1)):
        print("%s %s" % ("ok  " if ok else "FAIL", what))
        failed += not ok
    print("check_includes --selftest: %d layers and 2 cases, %d failed" % (len(WRONG), failed))
    return 1 if failed else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source-dir", required=True)
    ap.add_argument("--selftest", action="store_true")
    a = ap.parse_args()
    if set(WRONG) != set(LAYERS):
        raise SystemExit("check_includes: WRONG must name every layer")
    return selftest(a.source_dir) if a.selftest else check(a.source_dir)


if __name__ == "__main__":
    sys.exit(main())
