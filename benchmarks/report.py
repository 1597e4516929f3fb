"""Markdown tables from the benchmark results (dicts as written to JSON)."""

from __future__ import annotations

SPLIT_KEYS = ("kinematics", "task rows", "limits", "solver", "overhead")


def _fmt(x: float | None, digits: int = 1) -> str:
    return "—" if x is None else f"{x:.{digits}f}"


def _spread(values: list[float]) -> str:
    return f"{min(values):.0f}–{max(values):.0f}" if values else "—"


def comparison_markdown(results: list[dict]) -> str:
    """One table per problem, then the split and the cross-checks."""
    out: list[str] = []
    for res in results:
        out.append(
            f"### {res['problem']} (nv = {res['nv']}, dt = {res['dt'] * 1e3:.0f} ms, "
            f"{res['rounds']} × {res['steps_per_run']} steps)"
        )
        out.append("")
        out.append(
            f"Levels: {' / '.join('+'.join(lv) for lv in res['levels'])}. "
            f"Pink's best: **{res['pink_best']}**."
        )
        out.append("")
        out.append(
            "| contender | median µs | p95 µs | round medians | × Pink best | failures | "
            "q / v violations | track err mean / max (mm) |"
        )
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|")
        for s in res["summaries"]:
            ratio = res["ratios_to_pink_best"].get(s["label"])
            if s.get("timeouts") and not s["steps"]:
                out.append(f"| {s['label']} | stopped | — | — | — | {s['failures']} | — | — |")
                continue
            out.append(
                f"| {s['label']} | {s['median_us']:.1f} | {s['p95_us']:.1f} | "
                f"{_spread(s['round_medians_us'])} | {_fmt(ratio, 2)} | {s['failures']} | "
                f"{s['q_violations']} / {s['v_violations']} | "
                f"{s['track_err_mean_mm']:.2f} / {s['track_err_max_mm']:.2f} |"
            )
        out.append("")
        out.append("Split (mean µs per step, instrumented run):")
        out.append("")
        out.append("| contender | " + " | ".join(SPLIT_KEYS) + " | total |")
        out.append("|---|" + "---:|" * (len(SPLIT_KEYS) + 1))
        for s in res["summaries"]:
            sp = s.get("split_us") or {}
            out.append(
                f"| {s['label']} | "
                + " | ".join(_fmt(sp.get(k)) for k in SPLIT_KEYS)
                + f" | {_fmt(sp.get('total'))} |"
            )
        if res.get("cross_checks"):
            out.append("")
            out.append(
                "Cross-checks at the same configuration (max |Δv|, rad/s or m/s). 'free' = "
                "checked steps where the unconstrained reference already satisfies every "
                "limit, so the constrained answer must equal it; 'all' includes steps with "
                "limits binding (only same-QP references must still agree there):"
            )
            out.append("")
            out.append("| contender | reference | checked | free | max Δv free | max Δv all |")
            out.append("|---|---|---:|---:|---:|---:|")
            for c in res["cross_checks"]:
                out.append(
                    f"| {c['label']} | {c['reference']} | {c['checked_steps']} | "
                    f"{c['inactive_steps']} | {c['max_diff_inactive']:.1e} | "
                    f"{c['max_diff_all']:.1e} |"
                )
        for s in res["summaries"]:
            if s["failure_messages"]:
                out.append("")
                out.append(
                    f"First failures of {s['label']}: "
                    + "; ".join(f"`{m}`" for m in s["failure_messages"][:2])
                )
        out.append("")
    return "\n".join(out)
