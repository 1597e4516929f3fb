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
        placo = res.get("placo")
        out.append(
            f"Levels: {' / '.join('+'.join(lv) for lv in res['levels'])}. "
            f"Pink's best: **{res['pink_best']}**."
            + (f" placo (every task weighted): **{placo}**." if placo else "")
        )
        out.append("")
        out.append(
            "| contender | median µs | p95 µs | p99 µs | round medians | × Pink best | × placo | "
            "failures | q / v violations | track err mean / max (mm) |"
        )
        out.append("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
        for s in res["summaries"]:
            ratio = res["ratios_to_pink_best"].get(s["label"])
            ratio_placo = res.get("ratios_to_placo", {}).get(s["label"])
            if s.get("timeouts") and not s["steps"]:
                out.append(
                    f"| {s['label']} | stopped | — | — | — | — | — | {s['failures']} | — | — |"
                )
                continue
            out.append(
                f"| {s['label']} | {s['median_us']:.1f} | {s['p95_us']:.1f} | "
                f"{_fmt(s.get('p99_us'))} | "
                f"{_spread(s['round_medians_us'])} | {_fmt(ratio, 2)} | {_fmt(ratio_placo, 2)} | "
                f"{s['failures']} | {s['q_violations']} / {s['v_violations']} | "
                f"{s['track_err_mean_mm']:.2f} / {s['track_err_max_mm']:.2f} |"
            )
        out.append("")
        out.append(
            "Split (mean µs per step, instrumented run; placo's solve builds its rows, limits "
            "and QP in one C++ call, all under 'solver'):"
        )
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
                free = f"{c['max_diff_inactive']:.1e}" if c["inactive_steps"] else "—"
                out.append(
                    f"| {c['label']} | {c['reference']} | {c['checked_steps']} | "
                    f"{c['inactive_steps']} | {free} | {c['max_diff_all']:.1e} |"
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


def _best(summaries: list[dict], family: str, method: str | None = None) -> dict | None:
    """Fastest run of a family (and method) without failures or violations (else fastest)."""
    pool = [
        s
        for s in summaries
        if s["family"] == family
        and (method is None or s["method"] == method)
        and s["median_us"] == s["median_us"]
    ]
    clean = [s for s in pool if not (s["failures"] or s["q_violations"] or s["v_violations"])]
    pool = clean or pool
    return min(pool, key=lambda s: s["median_us"]) if pool else None


def _pcts(s: dict | None, solver: bool = False) -> str:
    if s is None:
        return "—"
    cell = f"{s['median_us']:.0f} / {s['p95_us']:.0f} / {_fmt(s.get('p99_us'), 0)}"
    return cell + (f" ({s['solver']})" if solver and s.get("solver") else "")


def _p50(s: dict | None) -> str:
    return "—" if s is None else f"{s['median_us']:.0f}"


def _ratio(s: dict | None, ref: dict | None) -> str:
    if s is None or ref is None:
        return "—"
    return f"{s['median_us'] / ref['median_us']:.2f}×"


def libraries_markdown(results: list[dict]) -> str:
    """One row per problem: placo, Pink's best, mink, taskqp weighted and lexicographic.

    µs per step as p50 / p95 / p99 (mink: p50); × placo is taskqp's median over
    placo's (every task weighted). Each library's fastest solver without
    failures or limit violations.
    """
    out = [
        "| problem | nv | placo p50 / p95 / p99 | Pink best p50 / p95 / p99 | mink p50 | "
        "taskqp weighted p50 / p95 / p99 | × placo | taskqp lexicographic p50 / p95 / p99 | "
        "× placo |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    hard_notes = []
    for res in results:
        ss = res["summaries"]
        placo = _best(ss, "placo", "weighted")
        pink = _best(ss, "pink")
        mink = _best(ss, "mink")
        weighted = _best(ss, "taskqp", "weighted")
        lexico = _best(ss, "taskqp", "lexicographic")
        out.append(
            f"| {res['problem']} | {res['nv']} | {_pcts(placo)} | {_pcts(pink, True)} | "
            f"{_p50(mink)} | "
            f"{_pcts(weighted, True)} | {_ratio(weighted, placo)} | {_pcts(lexico, True)} | "
            f"{_ratio(lexico, placo)} |"
        )
        for s in ss:
            if s["family"] == "placo" and s["method"] != "weighted" and s["steps"]:
                hard_notes.append(f"{res['problem']} {_pcts(s)}")
    if hard_notes:
        out += [
            "",
            "placo with the soles as hard constraints (p50 / p95 / p99 µs): "
            + "; ".join(hard_notes)
            + ".",
        ]
    return "\n".join(out)


def libraries_checks_markdown(results: list[dict]) -> str:
    """placo and mink velocities against taskqp weighted at their own states (max |Δv|)."""

    def cell(res: dict, label: str, reference_prefix: str) -> str:
        c = next(
            (
                c
                for c in res.get("cross_checks", [])
                if c["label"] == label and c["reference"].startswith(reference_prefix)
            ),
            None,
        )
        if c is None:
            return "—"
        free = f"{c['max_diff_inactive']:.0e}" if c["inactive_steps"] else "—"
        return f"{free} / {c['max_diff_all']:.0e} ({c['inactive_steps']}/{c['checked_steps']})"

    mink_labels = sorted(
        {s["label"] for res in results for s in res["summaries"] if s["family"] == "mink"}
    )
    mink_label = mink_labels[0] if mink_labels else "mink"
    out = [
        "max |Δv| (rad/s, m/s) on free steps / on all checked steps (free/checked). placo is "
        "compared with taskqp weighted at configuration-limit gain 1 (placo has no other), "
        "and with its own QP rebuilt from Pinocchio rows and solved by quadprog; mink with "
        "taskqp weighted on the problem as it is:",
        "",
        "| problem | placo vs taskqp weighted | placo vs its QP rebuilt | "
        f"{mink_label} vs taskqp weighted |",
        "|---|---:|---:|---:|",
    ]
    for res in results:
        out.append(
            f"| {res['problem']} | {cell(res, 'placo', 'taskqp weighted')} | "
            f"{cell(res, 'placo', 'placo')} | {cell(res, mink_label, 'taskqp weighted')} |"
        )
    out += [
        "",
        "What separates them: placo's frame error is the world position error plus the SO(3) "
        "log of the rotation, taskqp's (Pink's, mink's) the SE(3) log of the relative pose; "
        "the two differ with the size of the error (most on the planar tip, whose orientation "
        "is free, and while limits hold a hand behind its target). mink's `se3_jlog` returns "
        "the identity when the rotation error is below 1e-5 rad, dropping the "
        "translation–rotation coupling of the SE(3) log's Jacobian: on the step a target "
        "jumps (10 cm, no rotation) mink's velocity differs from Pink's and taskqp's.",
    ]
    return "\n".join(out)
