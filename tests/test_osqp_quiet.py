"""OSQP's C prints ("Polishing not needed ...") stay off standard output.

Both ways of running OSQP: the native backend and qpsolvers' OSQP.
"""

import subprocess
import sys

import pytest

SCRIPT = """
import numpy as np, taskqp as tq
stack = tq.Stack([[tq.LinearTask(np.eye(3), [0.1, 0.2, 0.3])]])
for _ in range(3):
    v = tq.solve(stack, np.zeros(3), 0.01, method="weighted", solver="osqp", fast_path=False,
                 limits=[tq.VelocityLimit(v_max=np.ones(3))])
print("v0=%.6f" % v[0])
"""


@pytest.mark.parametrize("solver", ["osqp", "qpsolvers:osqp"])
def test_osqp_prints_nothing_but_ours(solver):
    script = SCRIPT.replace('solver="osqp"', f"solver={solver!r}")
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines() == ["v0=0.100000"]
