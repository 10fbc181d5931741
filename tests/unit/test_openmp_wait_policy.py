"""``import bemdem`` makes OpenMP's idle threads sleep rather than spin, unless the user
chose a policy: a spinning thread that shares a core with another process stalls every
parallel region of an explicit step (benchmarks/README.md, ``dem_throughput.py``)."""

import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("given, expected", [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_wait_policy_defaults_to_passive_and_keeps_the_users(given, expected):
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    out = subprocess.run([sys.executable, "-c",
                          "import os, bemdem; print(os.environ['OMP_WAIT_POLICY'])"],
                         env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == expected
