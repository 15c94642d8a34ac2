#!/usr/bin/env python3
"""test_lcm_logger_e2e.py under pytest, for callers that run a script: the
vcan guest's case 301 (tests/vcan/cases/301_lcm_sil_logger.sh, docs/logging.md).
Takes that test's options (tests/lcm/conftest.py); the exit status is pytest's
(0: every check passed)."""
import os
import sys

import pytest

if __name__ == "__main__":
    test = os.path.join(os.path.dirname(os.path.abspath(__file__)), "test_lcm_logger_e2e.py")
    sys.exit(pytest.main(["-s", test] + sys.argv[1:]))
