#!/usr/bin/env python3
"""Decode a candump -l log with tools/wmr.dbc through cantools.

Every data frame must be a message of the DBC with the DBC's length and must
decode; error frames (id with CAN_ERR_FLAG) are counted, not decoded. With
--require-all every message of the DBC must occur at least once.
Usage: decode_candump_log.py DBC LOG [--require-all] [--allow-unknown-ids ID,..]
Exit status 0 when every frame is known, 1 otherwise (the first bad lines are printed).
The tests are tests/hal/test_candump_dbc.py (pytest), which call `Decoded`;
this command line is for people and tools/system-run.
"""
import re
import sys

try:
    import cantools
except ImportError:  # the tests skip or fail on their own
    cantools = None

LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3}|[0-9A-Fa-f]{8})#([0-9A-Fa-f]*)$")


class Decoded:
    """A log read with the DBC: frames per message name, the lines that are not its
    frames (each a sentence naming line, id and why), error frames, allowed foreign frames."""

    def __init__(self, db, path, allowed=()):
        self.seen, self.bad, self.errors, self.foreign, self.total = {}, [], 0, 0, 0
        with open(path, encoding="ascii") as f:
            for lineno, raw in enumerate(f, 1):
                raw = raw.strip()
                if raw:
                    self.total += 1
                    self.line(db, f"{path}:{lineno}", raw, allowed)

    def line(self, db, where, raw, allowed):
        m = LINE.match(raw)
        if not m:
            self.bad.append(f"{where}: not a candump -l line: {raw!r}")
            return
        can_id = int(m.group(3), 16)
        data = bytes.fromhex(m.group(4))
        if len(m.group(3)) == 8:
            if can_id & 0x20000000:
                self.errors += 1
            else:
                self.bad.append(f"{where}: extended id 0x{can_id:08X} is not on this bus")
            return
        if can_id in allowed:
            self.foreign += 1
            return
        try:
            msg = db.get_message_by_frame_id(can_id)
        except KeyError:
            self.bad.append(f"{where}: id 0x{can_id:03X} is not in the DBC: {raw}")
            return
        if len(data) != msg.length:
            self.bad.append(f"{where}: {msg.name} (0x{can_id:03X}) has {len(data)} bytes, the DBC says {msg.length}")
            return
        try:
            db.decode_message(can_id, data)
        except Exception as exc:  # cantools raises several kinds
            self.bad.append(f"{where}: {msg.name} does not decode: {exc}")
            return
        self.seen[msg.name] = self.seen.get(msg.name, 0) + 1

    def missing(self, db):
        return sorted(m.name for m in db.messages if m.name not in self.seen)

    def report(self):
        """The table of messages and the counts, as printed."""
        out = [f"{name:14s} {self.seen[name]}" for name in sorted(self.seen)]
        out.append(f"frames {self.total}, decoded {sum(self.seen.values())}, error frames {self.errors}, "
                   f"allowed foreign {self.foreign}, unknown {len(self.bad)}")
        return out


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    require_all = "--require-all" in argv
    allowed = set()
    for a in argv[1:]:
        if a.startswith("--allow-unknown-ids="):
            allowed = {int(x, 16) for x in a.split("=", 1)[1].split(",") if x}
    if len(args) != 2:
        print(__doc__)
        return 2
    db = cantools.database.load_file(args[0])
    d = Decoded(db, args[1], allowed)
    print("\n".join(d.report()))
    for b in d.bad[:20]:
        print(b)
    if require_all and d.missing(db):
        print("DBC messages that never occurred: " + ", ".join(d.missing(db)))
        return 1
    return 0 if not d.bad and d.total > 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
