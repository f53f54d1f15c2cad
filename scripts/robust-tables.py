#!/usr/bin/env python3
"""The README's tables of the robust design (issue #48), printed from the report JSON that
scripts/robust-report.sh writes — no number is typed in.

    scripts/robust-tables.py DIR

DIR holds, per test family F (cartpole-moderate, cartpole-moderate-confirm): F-vs-pid.json and
F-vs-mean.json (`qfi report --family … --json` with --reference the robust GA-PID and the robust
QFI's mean-gains PID), and bench.json (S1–S4). Prints Markdown: per family the controllers'
failures with Wilson intervals, then the aim's tests for the robust QFI against each reference
(Holm's correction over the family's situations), then the S1–S4 table.
"""
import json
import os
import sys

NAMES = {
    "robust": "robust QFI",
    "paper": "paper QFI",
    "pid": "GA-PID (same family, criterion, budget)",
    "mean": "robust QFI's mean-gains PID",
    "lqr": "LQR (whole state)",
    "s1s2": "GA-PID S1+S2 (paper design's baseline)",
}


def kind(label):
    if label.startswith("mean-gains:"):
        return "mean"
    if label.startswith("lqr:"):
        return "lqr"
    if "robust" in label:
        return "robust" if label.startswith("qfi:") else "pid"
    if label.startswith("qfi:"):
        return "paper"
    return "s1s2"


def holm(tests):
    """(better, worse) counts after Holm's correction over `tests`: (p, verdict) pairs."""
    tests = sorted(tests, key=lambda t: t[0])
    better = worse = 0
    m = len(tests)
    for k, (p, v) in enumerate(tests):
        if p >= 0.05 / (m - k):
            break
        better += v == "better"
        worse += v == "worse"
    return better, worse


def pct(x):
    return f"{100 * x:.1f} %"


def family_tables(d, fam):
    out = []
    rows = {}
    summary = None
    for ref in ["pid", "mean"]:
        path = os.path.join(d, f"{fam}-vs-{ref}.json")
        doc = json.load(open(path))
        rows[ref] = doc["rows"]
        if summary is None:
            summary = doc["family"]
    count, seeds, first = summary["count"], rows["pid"][0]["seeds"], None
    out.append(f"**{fam}** (seed {summary['seed']}, {count} situations × {seeds} seeds):\n")
    out.append("| controller | failed runs [95 % CI] | situations with a failure |")
    out.append("|---|---|---|")
    for r in summary["rows"]:
        lo, hi = r["failure_ci95"]
        out.append(
            f"| {NAMES[kind(r['controller'])]} | {r['failures']}/{r['runs']} = {pct(r['failures'] / r['runs'])} [{pct(lo)}, {pct(hi)}] | {r['situations_failing']} |"
        )
    out.append("")
    out.append("| robust QFI against | worse on failures (Holm) | better on failures (Holm; each at 5 %) | of the situations where either fails ≥ 5 %: better (Holm; each at 5 %) | lower mean ISE, of the situations both survive | ISE significantly lower / higher (Holm) |")
    out.append("|---|---|---|---|---|---|")
    verdicts = {}
    for ref in ["pid", "mean"]:
        rs = rows[ref]
        by = {}
        for r in rs:
            by.setdefault(r["situation"], {})[kind(r["controller"])] = r
        fail_tests, ise_tests, hard_tests = [], [], []
        fail_each_better = fail_each_worse = hard_each = 0
        lower = both = 0
        for situation, cell in by.items():
            q, b = cell["robust"], cell[ref]
            c = q["reference"]
            fail_tests.append((c["failures"]["p"], c["failures"]["verdict"]))
            fail_each_better += c["failures"]["verdict"] == "better"
            fail_each_worse += c["failures"]["verdict"] == "worse"
            hard = 20 * q["failures"] >= q["seeds"] or 20 * b["failures"] >= b["seeds"]
            if hard:
                hard_tests.append((c["failures"]["p"], c["failures"]["verdict"]))
                hard_each += c["failures"]["verdict"] == "better"
            if c.get("ise"):
                ise_tests.append((c["ise"]["p"], c["ise"]["verdict"]))
            if q["ise_mean"] is not None and b["ise_mean"] is not None:
                both += 1
                lower += q["ise_mean"] < b["ise_mean"]
        fb, fw = holm(fail_tests)
        hb, _ = holm(hard_tests)
        ib, iw = holm(ise_tests)
        verdicts[ref] = {"worse": fw, "hard": len(hard_tests), "hard_better": hb, "lower": lower, "both": both}
        out.append(
            f"| {NAMES[ref]} | {fw} (each at 5 %: {fail_each_worse}) | {fb} ({fail_each_better}) | {hb} of {len(hard_tests)} ({hard_each}) | {lower} of {both} ({pct(lower / both) if both else '—'}) | {ib} / {iw} |"
        )
    out.append("")
    return out, verdicts


def aim(verdicts):
    lines = []
    for ref, v in verdicts.items():
        never = v["worse"] == 0
        third = v["hard"] == 0 or 3 * v["hard_better"] >= v["hard"]
        sixty = v["both"] > 0 and 10 * v["lower"] >= 6 * v["both"]
        lines.append(
            f"against the {NAMES[ref]}: never significantly worse on failures — {'met' if never else 'not met'}; "
            f"significantly fewer failures in at least a third of the hard situations — {'met' if third else 'not met'} "
            f"({v['hard_better']} of {v['hard']}); lower ISE in at least 60 % of the situations both survive — "
            f"{'met' if sixty else 'not met'} ({v['lower']} of {v['both']})"
        )
    return lines


def bench(d):
    path = os.path.join(d, "bench.json")
    if not os.path.exists(path):
        return []
    doc = json.load(open(path))
    out = ["| situation | controller | failures [95 % CI] | ISE (rad²·s) [95 % CI] | against the GA-PID (failures; ISE) |", "|---|---|---|---|---|"]
    for r in doc["rows"]:
        lo, hi = r["failure_ci95"]
        ise = "—" if r["ise_mean"] is None else f"{r['ise_mean']:.5f} [{r['ise_ci95'][0]:.5f}, {r['ise_ci95'][1]:.5f}]"
        c = r.get("reference")
        versus = "—" if not c else f"{c['failures']['verdict'].replace('_', ' ')}; {(c.get('ise') or {}).get('verdict', '—').replace('_', ' ')}"
        out.append(f"| {r['situation']} | {NAMES[kind(r['controller'])]} | {r['failures']}/{r['seeds']} [{pct(lo)}, {pct(hi)}] | {ise} | {versus} |")
    return out


def main():
    d = sys.argv[1]
    for fam in ["cartpole-moderate", "cartpole-moderate-confirm"]:
        if not os.path.exists(os.path.join(d, f"{fam}-vs-pid.json")):
            continue
        tables, verdicts = family_tables(d, fam)
        print("\n".join(tables))
        print("Aim on " + fam + ": " + "; ".join(aim(verdicts)) + ".\n")
    b = bench(d)
    if b:
        print("\n".join(b))


if __name__ == "__main__":
    main()
