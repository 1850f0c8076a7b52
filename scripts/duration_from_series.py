#!/usr/bin/env python3
"""What a shorter run would have answered, read from a long run's series (docs/accuracy.md
"Duration from one long run").

A run is deterministic, so a run of duration T follows the same trajectory as a longer run
up to T, and its answer is the engine's measurement (docs/model.md "What is measured") on
the last `numerics.steady_state_cycles` cycles before T. This script makes that fit on the
stored series (scripts/paper_figures.py `windowed`: every `output.sample_interval_s`, not
the engine's own 32 samples a cycle, so it can differ from a real run of T in the third
decimal; tests/duration_from_series_test.py bounds that against real shorter runs).

usage: scripts/duration_from_series.py EXPORT.jsonl[.gz]... [--sweep NAME]
                                       [--durations 0.05,0.1,...]
Prints, per job with a series, a markdown table of T, transmissibility_dB,
damping_effect_dB and the change from the full run's figure.
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paper_figures  # noqa: E402


def duration_table(job, durations):
    """[(T, transmissibility_dB, damping_effect_dB)] for each T the series covers, the
    run's own duration last."""
    result = job.result
    full_s = job.columns()[0][-1]
    cycles = job.scene["numerics"].get("steady_state_cycles", 10)
    ends = [d for d in durations if d < full_s - 1e-6] + [full_s]
    rows = []
    for end, fit in sorted(paper_figures.windowed(job, cycles, ends).items()):
        transmissibility = 20 * math.log10(fit["Z1"] / result["excitation_amplitude_m"])
        rows.append((end, transmissibility, result["bare_transmissibility_dB"] - transmissibility))
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("exports", nargs="+", help="files `granudamp export` wrote")
    parser.add_argument("--sweep", help="only this sweep's jobs")
    parser.add_argument("--durations", default="0.05,0.1,0.15,0.2,0.25,0.3,0.4,0.5",
                        help="comma-separated durations T in s (those the run did not reach "
                             "are left out)")
    args = parser.parse_args()
    durations = [float(d) for d in args.durations.split(",")]
    found = False
    for name, jobs in sorted(paper_figures.load(args.exports).items()):
        if args.sweep and name != args.sweep:
            continue
        for job in jobs:
            if not (job.result and job.series):
                continue
            found = True
            rows = duration_table(job, durations)
            r = job.result
            print(f"\n### {name} {job.identity[:12]}: {r.get('granule_count')} granules, "
                  f"{r['frequency_Hz']:g} Hz, run of {rows[-1][0]:.4g} s")
            print(f"stored answer: transmissibility_dB {r['transmissibility_dB']:.4f}, "
                  f"damping_effect_dB {r['damping_effect_dB']:.4f}\n")
            print("| duration T (s) | transmissibility_dB | damping_effect_dB | change from full run (dB) |")
            print("|---|---|---|---|")
            for end, transmissibility, effect in rows:
                print(f"| {end:.4g} | {transmissibility:.4f} | {effect:.4f} | "
                      f"{transmissibility - rows[-1][1]:+.4f} |")
    if not found:
        sys.exit("duration_from_series.py: no result with a series in " + ", ".join(args.exports))


if __name__ == "__main__":
    main()
