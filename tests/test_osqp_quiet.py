"""The OSQP backend keeps OSQP's C prints ("Polishing not needed ...") off standard output."""

import subprocess
import sys

SCRIPT = """
import numpy as np, taskqp as tq
stack = tq.Stack([[tq.LinearTask(np.eye(3), [0.1, 0.2, 0.3])]])
for _ in range(3):
    v = tq.solve(stack, np.zeros(3), 0.01, method="weighted", solver="osqp", fast_path=False,
                 limits=[tq.VelocityLimit(v_max=np.ones(3))])
print("v0=%.6f" % v[0])
"""


def test_osqp_prints_nothing_but_ours():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip().splitlines() == ["v0=0.100000"]
