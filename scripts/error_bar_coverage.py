#!/usr/bin/env python3
"""The error bar's coverage check (docs/accuracy.md "The error bar").

    scripts/error_bar_coverage.py examples/studies/results/heldout-error-bars.jsonl.gz \
        [--markdown]

Reads a `granudamp export` of the sweeps `study-heldout-error-bars-<T>s`
(examples/studies/22-heldout-error-bars-*.json): the ten held-out variants of the quick
scene (21-heldout-fine.json, which the accuracy table was not made from) at several
excitation times T, the longest (0.3 s, the study's reference settings) their fine answer.
For each shorter job it compares the realised error |D - D_fine| of the same variant with
the job's own error bar 2u (u = damping_effect_uncertainty_dB) and counts how often 2u
covers it, per T and over all; the goal is at least 90 %.

Plain Python 3 standard library.
"""
import argparse
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from accuracy_study import read_export  # noqa: E402

PREFIX = "study-heldout-error-bars-"
# study-heldout-error-bars-0.15s (the first set, a) or study-heldout-error-bars-b-0.15s
NAME = re.compile(r"^study-heldout-error-bars-(?:([a-z])-)?([0-9.]+)s$")
SWEPT = ("granules.mass_kg", "excitation.frequency_Hz", "excitation.acceleration_m_s2",
         "granules.friction_granule", "granules.friction_wall")


def rows_of(path):
    """One row per job: (T, variant key, D, u, drift, setting term, warnings)."""
    sweeps, jobs, results = read_export(path)
    rows = []
    for where, job in jobs:
        name, _ = sweeps[(where, job["sweep"])]
        named = NAME.match(name)
        if not named:
            continue
        result = results.get(job["identity"])
        if result is None:
            continue
        r = json.loads(result["result_json"])
        duration_s = float(named.group(2))
        parameters = dict((p, v) for p, v in job["parameters"])
        key = tuple(parameters[p] for p in SWEPT)
        rows.append({"set": named.group(1) or "a", "T_s": duration_s, "key": key, "D_dB": r["damping_effect_dB"],
                     "u_dB": r.get("damping_effect_uncertainty_dB"),
                     "terms": r.get("uncertainty", {}), "warnings": r.get("warnings", [])})
    return rows


def coverage(rows):
    """The shorter jobs beside their fine answer, and the share 2u covers."""
    longest = max(r["T_s"] for r in rows)
    fine = {(r["set"], r["key"]): r["D_dB"] for r in rows if r["T_s"] == longest}
    checked = []
    for r in rows:
        at = (r["set"], r["key"])
        if r["T_s"] == longest or at not in fine or r["u_dB"] is None:
            continue
        error = abs(r["D_dB"] - fine[at])
        checked.append(dict(r, fine_dB=fine[at], error_dB=error, covered=error <= 2 * r["u_dB"]))
    checked.sort(key=lambda c: (c["set"], c["T_s"], c["key"]))
    return longest, checked


def number(v, digits=3):
    return "null" if v is None else f"{v:.{digits}f}"


def markdown(longest, checked):
    lines = ["| set | T (s) | mass_kg, f_Hz, a_m_s2, mu2, mu1 | D (dB) | fine D (dB) | |D - fine| (dB) "
             "| u (dB) | drift / setting / seed (dB) | 2u covers | warnings |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in checked:
        t = c["terms"]
        lines.append(
            f"| {c['set']} | {c['T_s']:g} | {', '.join(f'{v:g}' for v in c['key'])} | {c['D_dB']:.3f} "
            f"| {c['fine_dB']:.3f} | {c['error_dB']:.3f} | {c['u_dB']:.3f} "
            f"| {number(t.get('drift_dB'))} / {number(t.get('setting_dB'))} / "
            f"{number(t.get('seed_scatter_dB'))} | {'yes' if c['covered'] else '**no**'} "
            f"| {len(c['warnings'])} |")
    lines.append("")
    for group, T in sorted({(c["set"], c["T_s"]) for c in checked}):
        at = [c for c in checked if (c["set"], c["T_s"]) == (group, T)]
        n = sum(c["covered"] for c in at)
        lines.append(f"- set {group}, {T:g} s: 2u covers {n} of {len(at)} ({100 * n / len(at):.0f} %), "
                     f"median u {sorted(c['u_dB'] for c in at)[len(at) // 2]:.3f} dB, "
                     f"largest error {max(c['error_dB'] for c in at):.3f} dB.")
    for group in sorted({c["set"] for c in checked}):
        at = [c for c in checked if c["set"] == group]
        n = sum(c["covered"] for c in at)
        lines.append(f"- Set {group}: 2u covers {n} of {len(at)} ({100 * n / len(at):.0f} %).")
    n = sum(c["covered"] for c in checked)
    lines.append(f"- All: 2u covers {n} of {len(checked)} ({100 * n / len(checked):.0f} %); "
                 f"the fine answer is each variant's {longest:g} s job.")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export")
    parser.add_argument("--markdown", action="store_true", help="print the table for the docs")
    args = parser.parse_args()
    longest, checked = coverage(rows_of(args.export))
    if not checked:
        sys.exit(f"{args.export}: no {PREFIX}* jobs with an error bar beside a fine answer")
    if args.markdown:
        print(markdown(longest, checked))
    else:
        n = sum(c["covered"] for c in checked)
        print(f"2u covers {n} of {len(checked)} held-out jobs ({100 * n / len(checked):.0f} %)")


if __name__ == "__main__":
    main()
