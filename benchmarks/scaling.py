"""How the time per step grows with the number of priority levels and with the DoF.

    python benchmarks/scaling.py --steps 1000 --out benchmarks/results

Levels: the same eight Talos tasks (soles, CoM, grippers, torso, base,
posture) split into 1–8 contiguous levels, so only the hierarchy changes, not
the rows. DoF: planar chains of 7–100 joints (tip position over posture), and
Talos. Every point is the median over interleaved rounds.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import harness
import problems as pb

LEVEL_COUNTS = (1, 2, 3, 4, 5, 6, 7, 8)
CHAIN_SIZES = (7, 10, 20, 38, 50, 100)


def _runners(problem: pb.Problem, with_pink: bool) -> list[harness.Runner]:
    out: list[harness.Runner] = []
    if with_pink:
        out += [
            harness.PinkRunner(problem, s)
            for s in ("daqp", "quadprog")
            if s in harness.pink_solvers()
        ]
    out += [harness.TaskqpRunner(problem, m) for m in harness.taskqp_methods()]
    out.append(harness.TaskqpRunner(problem, "nullspace"))
    return out


def _point(
    problem: pb.Problem, steps: int, warmup: int, rounds: int, with_pink: bool, log=print
) -> dict[str, float]:
    runners = _runners(problem, with_pink)
    summaries = harness.alternate(runners, steps, warmup, rounds, log=lambda s: None)
    out: dict[str, float] = {}
    pink = [s for s in summaries if s.family == "pink"]
    if pink:
        out["pink best"] = min(s.median_us for s in pink)
    for s in summaries:
        if s.family == "taskqp":
            out[s.method] = s.median_us
            out[f"{s.method} failures"] = s.failures
    log(
        f"  {problem.name:<24} "
        + "  ".join(f"{k} {v:7.1f}" for k, v in out.items() if not k.endswith("failures"))
    )
    return out


def levels_scaling(steps: int, warmup: int, rounds: int, log=print) -> list[dict]:
    log("== scaling with the number of levels (Talos, same 8 tasks)")
    rows = []
    for k in LEVEL_COUNTS:
        row = {"levels": k, **_point(pb.talos_levels(k), steps, warmup, rounds, k == 1, log)}
        rows.append(row)
    return rows


def dof_scaling(steps: int, warmup: int, rounds: int, log=print) -> list[dict]:
    log("== scaling with the DoF (planar chains, Talos)")
    rows = []
    for n in CHAIN_SIZES:
        rows.append(
            {
                "robot": f"planar{n}",
                "nv": n,
                **_point(pb.planar(n), steps, warmup, rounds, True, log),
            }
        )
    rows.append(
        {"robot": "talos", "nv": 38, **_point(pb.talos(), steps, warmup, rounds, True, log)}
    )
    return rows


def growth(x: np.ndarray, y: np.ndarray) -> dict[str, float]:
    """Least-squares line ``y = a + b x`` and log–log slope (exponent of a power law)."""
    b, a = np.polyfit(x, y, 1)
    k = np.polyfit(np.log(x), np.log(y), 1)[0]
    return {
        "intercept_us": float(a),
        "slope_us": float(b),
        "loglog_exponent": float(k),
        "last_over_first": float(y[-1] / y[0]),
    }


def fits(levels: list[dict], dof: list[dict]) -> dict:
    out: dict = {"levels": {}, "dof": {}}
    for key in ("lexicographic", "nullspace", "weighted"):
        if levels and key in levels[0]:
            x = np.array([r["levels"] for r in levels], dtype=float)
            out["levels"][key] = growth(x, np.array([r[key] for r in levels]))
    chains = [r for r in dof if r["robot"].startswith("planar")]
    for key in ("lexicographic", "nullspace", "weighted", "pink best"):
        if chains and key in chains[0]:
            x = np.array([r["nv"] for r in chains], dtype=float)
            out["dof"][key] = growth(x, np.array([r[key] for r in chains]))
    return out


def plot(levels: list[dict], dof: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    styles = {"lexicographic": "o-", "weighted": "s-", "nullspace": "^-", "pink best": "k--"}
    for key, style in styles.items():
        if key != "pink best" and levels and key in levels[0]:
            ax1.plot(
                [r["levels"] for r in levels],
                [r[key] for r in levels],
                style,
                label=f"taskqp {key}",
            )
    if levels and "pink best" in levels[0]:
        ax1.axhline(levels[0]["pink best"], color="k", ls="--", label="Pink best (weighted)")
    ax1.set_xlabel("priority levels (same 8 Talos tasks)")
    ax1.set_ylabel("µs per step (median)")
    ax1.set_title("Talos 38-DoF: time vs levels")
    ax1.set_ylim(bottom=0)
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8)
    chains = [r for r in dof if r["robot"].startswith("planar")]
    for key, style in styles.items():
        if chains and key in chains[0]:
            label = "Pink best" if key == "pink best" else f"taskqp {key}"
            ax2.loglog([r["nv"] for r in chains], [r[key] for r in chains], style, label=label)
    talos = next((r for r in dof if r["robot"] == "talos"), None)
    if talos:
        for key, marker in (("lexicographic", "o"), ("weighted", "s"), ("pink best", "x")):
            if key in talos:
                ax2.plot([38], [talos[key]], marker, color="red", ms=9, mfc="none")
        ax2.annotate(
            "Talos (red)",
            (38, talos.get("lexicographic", 1.0)),
            fontsize=8,
            xytext=(5, 5),
            textcoords="offset points",
        )
    ax2.set_xlabel("DoF (planar chain: tip position / posture)")
    ax2.set_ylabel("µs per step (median)")
    ax2.set_title("time vs DoF")
    ax2.grid(alpha=0.3, which="both")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def markdown(levels: list[dict], dof: list[dict], fit: dict) -> str:
    keys = [
        k
        for k in ("lexicographic", "weighted", "nullspace", "pink best")
        if (levels and k in levels[0]) or (dof and k in dof[0])
    ]
    out = [
        "### Time per step vs number of levels (Talos, the same 8 tasks regrouped)",
        "",
        "| levels | " + " | ".join(k for k in keys if k != "pink best") + " |",
        "|---:|" + "---:|" * len([k for k in keys if k != "pink best"]),
    ]
    for r in levels:
        out.append(
            f"| {r['levels']} | "
            + " | ".join(f"{r[k]:.1f}" for k in keys if k != "pink best" and k in r)
            + " |"
        )
    if levels and "pink best" in levels[0]:
        out += [
            "",
            f"Pink's best weighted step on the same tasks: {levels[0]['pink best']:.1f} µs.",
        ]
    out += [
        "",
        "### Time per step vs DoF",
        "",
        "| robot | nv | " + " | ".join(keys) + " |",
        "|---|---:|" + "---:|" * len(keys),
    ]
    for r in dof:
        out.append(
            f"| {r['robot']} | {r['nv']} | "
            + " | ".join(f"{r[k]:.1f}" if k in r else "—" for k in keys)
            + " |"
        )
    out += [
        "",
        "Fits: levels → least-squares µs per added level; DoF → log–log exponent over "
        "7–100 joints (flattened by the constant per-step overhead) and the local exponent "
        "between 50 and 100 joints, where the linear algebra dominates.",
        "",
        "| series | slope µs/level | t(8)/t(1) | DoF exponent 7–100 | exponent 50→100 | "
        "t(100)/t(7) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    by_nv = {r["nv"]: r for r in dof if r["robot"].startswith("planar")}
    for key in keys:
        lv, dv = fit["levels"].get(key), fit["dof"].get(key)
        row = f"| {key} | "
        row += f"{lv['slope_us']:.1f} | {lv['last_over_first']:.2f} | " if lv else "— | — | "
        if dv and 50 in by_nv and 100 in by_nv and key in by_nv[50]:
            local = np.log(by_nv[100][key] / by_nv[50][key]) / np.log(2.0)
            row += f"{dv['loglog_exponent']:.2f} | {local:.2f} | {dv['last_over_first']:.1f} |"
        else:
            row += "— | — | — |"
        out.append(row)
    return "\n".join(out)


def run(steps: int, warmup: int, rounds: int, out: Path, log=print) -> dict:
    levels = levels_scaling(steps, warmup, rounds, log)
    dof = dof_scaling(steps, warmup, rounds, log)
    fit = fits(levels, dof)
    plot(levels, dof, out / "scaling.png")
    return {"levels": levels, "dof": dof, "fits": fit, "markdown": markdown(levels, dof, fit)}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--warmup", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = parser.parse_args(argv)
    res = run(args.steps, args.warmup, args.rounds, args.out)
    (args.out / "scaling.json").write_text(json.dumps(res, indent=1))
    print(res["markdown"])


if __name__ == "__main__":
    main()
