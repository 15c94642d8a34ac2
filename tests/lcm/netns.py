"""A private network namespace for LCM multicast in tests: lo up and the
multicast route 239.0.0.0/8 on lo, so that udpm:// traffic never reaches the
host's other interfaces (docs/logging.md). Needs root (ip netns)."""

import os
import subprocess


class NetNs:
    """enabled=False: run in the current namespace (the vcan guest, whose only
    network is lo: multicast cannot leave it)."""

    def __init__(self, tag, enabled=True):
        self.name = "wmrtest-%s-%d" % (tag, os.getpid())
        self.enabled = enabled

    def __enter__(self):
        if not self.enabled:
            return self
        subprocess.run(["ip", "netns", "add", self.name], check=True)
        try:
            subprocess.run(["ip", "-n", self.name, "link", "set", "lo", "up"], check=True)
            subprocess.run(["ip", "-n", self.name, "route", "add", "239.0.0.0/8", "dev", "lo"], check=True)
        except Exception:
            self.__exit__(None, None, None)
            raise
        return self

    def cmd(self, argv):
        """argv run inside the namespace."""
        if not self.enabled:
            return list(argv)
        return ["ip", "netns", "exec", self.name] + list(argv)

    def __exit__(self, *exc):
        if not self.enabled:
            return False
        subprocess.run(["ip", "netns", "del", self.name], check=False)
        return False
