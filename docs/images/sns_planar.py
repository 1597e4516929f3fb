"""Make ``docs/images/sns_planar.png``: the planar arm of the SNS tutorial at its limits.

Runs ``docs/tutorials/sns_at_the_limits.py`` (closed form, SNS, lexicographic
QP on the same reach) and draws, left to right: the tip's paths and the final
arms, the most bent joint against its limit, and SNS's scale of the tip's
level with the joints it held. Run it with ``python docs/images/sns_planar.py``.
"""

from __future__ import annotations

import runpy
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

HERE = Path(__file__).resolve().parent
TUTORIAL = HERE.parent / "tutorials" / "sns_at_the_limits.py"
STYLE = {
    "nullspace": ("closed form (no limits)", "tab:red", "--"),
    "sns": ("SNS", "tab:blue", "-"),
    "lexicographic": ("lexicographic QP", "tab:green", ":"),
}


def _arm(q: np.ndarray, length: float) -> np.ndarray:
    """Joint and tip positions (m) of a planar chain at ``q`` (rad)."""
    angles = np.cumsum(q)
    steps = length * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])


def main() -> None:
    ns = runpy.run_path(str(TUTORIAL), run_name="sns_figure")
    results, target, dt = ns["results"], ns["target"], ns["dt"]
    fig, (ax_path, ax_joint, ax_scale) = plt.subplots(1, 3, figsize=(13, 4.2))
    for method, (label, color, line) in STYLE.items():
        r = results[method]
        ax_path.plot(r["tip"][:, 0], r["tip"][:, 1], line, color=color, label=label)
        arm = _arm(r["q"][-1], 0.3)
        ax_path.plot(arm[:, 0], arm[:, 1], "o-", color=color, alpha=0.45, lw=2, ms=3)
        joint = int(np.argmax(np.max(np.abs(results["nullspace"]["q"]), axis=0)))
        t = np.arange(r["q"].shape[0]) * dt
        ax_joint.plot(t, r["q"][:, joint], line, color=color, label=label)
    ax_path.plot(*target[:2], "k*", ms=12, label="target")
    ax_path.set_aspect("equal")
    ax_path.set_xlabel("x (m)")
    ax_path.set_ylabel("y (m)")
    ax_path.set_title("tip paths and final arms")
    ax_path.legend(fontsize=8, loc="lower left")
    ax_joint.axhline(1.2, color="k", lw=0.8)
    ax_joint.text(0.0, 1.21, "limit", fontsize=8, va="bottom")
    ax_joint.set_xlabel("time (s)")
    ax_joint.set_ylabel(f"joint {joint + 1} (rad)")
    ax_joint.set_title("the most bent joint")
    sns = results["sns"]
    t = np.arange(len(sns["scales"])) * dt
    ax_scale.plot(t, sns["scales"], color="tab:blue", label="scale of the tip's level")
    held = np.array([len(names) for names in sns["saturated"]])
    ax_scale.step(t, held / 4.0, where="post", color="tab:orange", label="saturated joints / 4")
    ax_scale.set_ylim(-0.05, 1.05)
    ax_scale.set_xlabel("time (s)")
    ax_scale.set_title("SNS: task scale and saturation")
    ax_scale.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    out = HERE / "sns_planar.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
