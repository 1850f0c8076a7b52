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
                                       [--durations 0.05,0.1,...] [--stop-rules]
Prints, per job with a series, a markdown table of T, transmissibility_dB,
damping_effect_dB and the change from the full run's figure. With --stop-rules, also
where a steady-state stop rule would have ended the run and what it would have answered
(`stop_rule`): the duration knob's other half, read from the same series.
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


STOP_RULES = [(10, 0.01), (10, 0.005), (20, 0.01), (20, 0.005), (20, 0.002)]


def stop_rule(job, cycles, tolerance):
    """Where a run that stops at steady state would have stopped: it measures the link
    amplitude over consecutive windows of `cycles` drive cycles from the start of the
    excitation (ends at k * cycles / f, k = 1, 2, ...) and stops at the end of the first
    window whose amplitude differs from the window before by less than `tolerance`,
    relative: the engine's own steady-state test (docs/model.md "What is measured"). Its
    answer is the measurement over that last window. Returns (T, transmissibility_dB) or
    None where the series ends first."""
    f = job.scene["excitation"]["frequency_Hz"]
    span = cycles / f
    full_s = job.columns()[0][-1]
    ends = [k * span for k in range(1, int(full_s / span + 1e-9) + 1)]
    fits = paper_figures.windowed(job, cycles, ends)
    previous = None
    for end in ends:
        if end not in fits:
            continue
        amplitude = fits[end]["Z1"]
        if previous is not None and abs(amplitude - previous) / amplitude < tolerance:
            return end, 20 * math.log10(amplitude / job.result["excitation_amplitude_m"])
        previous = amplitude
    return None


STEADY_RULES = [(0.05, 10, 0.1), (0.1, 10, 0.1), (0.05, 20, 0.1), (0.02, 10, 0.1)]


def steady_stop(job, tolerance_dB, window_cycles, min_duration_s):
    """Where the engine's `numerics.stop` rule "steady" (engine/steady_stop.cpp, docs/numerics.md
    "Stopping at a steady state") would have ended the run, and what it would have
    answered: windows of `window_cycles` cycles from the start of the excitation, level
    20 log10 |Z1| each; stop at the first window end t >= min_duration_s where the last three
    levels span less than tolerance_dB and the least-squares slope over the windows of the
    second half of the time so far, times the time left to the run's end, is below
    tolerance_dB. The answer is the engine's measurement, the last
    `steady_state_cycles` cycles before t. Returns (t, transmissibility_dB), or None where
    the rule is not met before the series ends (the engine then runs the full duration)."""
    f = job.scene["excitation"]["frequency_Hz"]
    span = window_cycles / f
    full_s = job.columns()[0][-1]
    ends = [k * span for k in range(1, int(full_s / span + 1e-9) + 1)]
    fits = paper_figures.windowed(job, window_cycles, ends)
    times, levels = [], []
    for end in ends:
        if end not in fits:
            continue
        times.append(end)
        levels.append(20 * math.log10(fits[end]["Z1"]))
        if len(levels) < 3 or end < min_duration_s - 1e-12:
            continue
        last = levels[-3:]
        first = len(times) - 3
        while first > 0 and times[first - 1] >= 0.5 * end - 1e-12:
            first -= 1
        t, y = times[first:], levels[first:]
        mean_t, mean_y = sum(t) / len(t), sum(y) / len(y)
        slope = (sum((a - mean_t) * (b - mean_y) for a, b in zip(t, y)) /
                 sum((a - mean_t) ** 2 for a in t))
        if max(last) - min(last) < tolerance_dB and abs(slope) * max(0.0, full_s - end) < tolerance_dB:
            answer = duration_table(job, [end])[0]
            return end, answer[1]
    return None


def steady_summary(exports, sweep, min_s):
    """One row per `numerics.stop` setting over the coupled runs of at least `min_s`: how
    many would have stopped early, the median share of the run they took, and the median,
    largest and share-within-tolerance of |answer - full run's answer|."""
    unique = coupled_runs(exports, sweep, min_s)
    if not unique:
        sys.exit(f"duration_from_series.py: no coupled run of at least {min_s} s with a series")
    print(f"{len(unique)} coupled runs of at least {min_s:g} s (each job once); change = the "
          "stopped run's damping effect minus the full run's\n")
    print("| tolerance_dB, window_cycles, min_duration_s | stopped early | median share of the run "
          "(all runs) | median abs change (dB) | largest abs change (dB) | within tolerance |")
    print("|---|---|---|---|---|---|")
    for tolerance, cycles, min_duration in STEADY_RULES:
        shares, changes = [], []
        for job in unique:
            full = duration_table(job, [])[-1]
            stop = steady_stop(job, tolerance, cycles, min_duration)
            shares.append(stop[0] / full[0] if stop else 1.0)
            changes.append(abs(stop[1] - full[1]) if stop else 0.0)
        early = sum(1 for x in shares if x < 1.0)
        within = sum(1 for c in changes if c <= tolerance)
        print(f"| {tolerance:g}, {cycles}, {min_duration:g} | {early} of {len(unique)} | "
              f"{median(shares):.2f} | {median(changes):.3f} | {max(changes):.3f} | "
              f"{within} of {len(unique)} |")


def coupled_runs(exports, sweep, min_s, time_step_s=None):
    """The coupled runs of at least `min_s` with a series, each job once; with
    `time_step_s`, only those whose scene sets that step (relative 1e-6)."""
    seen, runs = set(), []
    for name, jobs in sorted(paper_figures.load(exports).items()):
        if sweep and name != sweep:
            continue
        for job in jobs:
            if not (job.result and job.series) or job.result.get("model") == "prescribed":
                continue
            if job.columns()[0][-1] < min_s - 1e-3 or job.identity in seen:
                continue
            step = job.scene["numerics"].get("time_step_s")
            if time_step_s is not None and not (isinstance(step, (int, float)) and
                                                abs(step - time_step_s) <= 1e-6 * time_step_s):
                continue
            seen.add(job.identity)
            job.sweep = name
            runs.append(job)
    return runs


def duration_summary(exports, sweep, min_s, durations, time_step_s, plan_rows=None):
    """One row per duration T over the coupled runs of at least `min_s` (at `time_step_s`
    if given): the median and largest |damping effect at T - the full run's|, the run
    with the largest, and the runs' granule counts. The planner's rows measured on a
    scene family are read from it (engine/accuracy_table.cpp)."""
    runs = coupled_runs(exports, sweep, min_s, time_step_s)
    if not runs:
        sys.exit(f"duration_from_series.py: no coupled run of at least {min_s} s with a series")
    counts = sorted(job.result.get("granule_count") or 0 for job in runs)
    if plan_rows is not None:
        return print_plan_rows(runs, durations, counts, *plan_rows)
    step = f" at time_step_s {time_step_s:g}" if time_step_s is not None else ""
    print(f"{len(runs)} coupled runs of at least {min_s:g} s{step} (each job once), "
          f"{counts[0]} to {counts[-1]} granules; change = the damping effect at T minus the "
          "full run's\n")
    print("| duration T (s) | runs | median abs change (dB) | largest abs change (dB) | "
          "largest in |")
    print("|---|---|---|---|---|")
    tables = [(job, duration_table(job, durations)) for job in runs]
    for T in durations:
        changes = []
        for job, rows in tables:
            full = rows[-1]
            at = [r for r in rows[:-1] if abs(r[0] - T) < 1e-9]
            if at:
                changes.append((abs(at[0][2] - full[2]), job))
        if not changes:
            continue
        largest = max(changes, key=lambda c: c[0])
        print(f"| {T:g} | {len(changes)} | {median([c for c, _ in changes]):.3f} | "
              f"{largest[0]:.3f} | {largest[1].sweep} {largest[1].identity[:12]} |")


def print_plan_rows(runs, durations, counts, family, noise_floor_dB, fraction_of_auto):
    """The planner's rows for a study bed (engine/accuracy_table.cpp, written by
    scripts/make_accuracy_table.sh): per duration T, the largest |change| over the runs plus
    the bed's noise floor, at the runs' step as a fraction of the automatic one; then the
    bed's family line (its runs' fewest and most granules, its noise floor)."""
    tables = [duration_table(job, durations) for job in runs]
    for T in durations:
        changes = [abs(at[0][2] - rows[-1][2]) for rows in tables
                   for at in [[r for r in rows[:-1] if abs(r[0] - T) < 1e-9]] if at]
        if len(changes) < len(runs):
            continue  # a duration some run did not reach is not a row
        error = round(max(changes) + noise_floor_dB, 3)
        print(f'      {{"dt {fraction_of_auto:g} x auto, {T:g} s", {fraction_of_auto:g}, {T:g}, 1, '
              f'{error:.3f}, "{family}", StudyBed::{family}}},')
    print(f"// family {family} {counts[0]} {counts[-1]} {noise_floor_dB:g} "
          f"({len(runs)} coupled runs)")


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if len(xs) % 2 else 0.5 * (xs[len(xs) // 2 - 1] + xs[len(xs) // 2])


def stop_summary(exports, sweep, min_s):
    """One row per stop rule over the runs of at least `min_s`: how many stopped within
    the run, the median and largest share of the run they took, and the largest and median
    change of the transmissibility from the full run's answer."""
    runs = [job for name, jobs in sorted(paper_figures.load(exports).items())
            if not sweep or name == sweep
            for job in jobs if job.result and job.series and job.columns()[0][-1] >= min_s - 1e-3]
    if not runs:
        sys.exit(f"duration_from_series.py: no run of at least {min_s} s with a series")
    print(f"{len(runs)} runs of at least {min_s:g} s; change = stop rule's answer minus the full "
          "run's (transmissibility_dB, which is the damping effect's change with the sign "
          "turned)\n")
    print("| stop rule: window (cycles), tolerance | stopped within the run | median share "
          "of the run | largest share | median abs change (dB) | largest abs change (dB) |")
    print("|---|---|---|---|---|---|")
    median = lambda xs: sorted(xs)[len(xs) // 2] if len(xs) % 2 else \
        0.5 * (sorted(xs)[len(xs) // 2 - 1] + sorted(xs)[len(xs) // 2])
    for cycles, tolerance in STOP_RULES:
        shares, changes = [], []
        for job in runs:
            full = duration_table(job, [])[-1]
            stop = stop_rule(job, cycles, tolerance)
            if stop is not None:
                shares.append(stop[0] / full[0])
                changes.append(abs(stop[1] - full[1]))
        if not shares:
            print(f"| {cycles}, {tolerance:g} | 0 of {len(runs)} | | | | |")
            continue
        print(f"| {cycles}, {tolerance:g} | {len(shares)} of {len(runs)} | {median(shares):.2f} | "
              f"{max(shares):.2f} | {median(changes):.3f} | {max(changes):.3f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("exports", nargs="+", help="files `granudamp export` wrote")
    parser.add_argument("--sweep", help="only this sweep's jobs")
    parser.add_argument("--durations", default="0.05,0.1,0.15,0.2,0.25,0.3,0.4,0.5",
                        help="comma-separated durations T in s (those the run did not reach "
                             "are left out)")
    parser.add_argument("--stop-rules", action="store_true",
                        help="also where each steady-state stop rule (window cycles, relative "
                             "tolerance) would have stopped, and its answer's change")
    parser.add_argument("--stop-summary", type=float, metavar="MIN_S",
                        help="instead of the tables: each stop rule over every run of at "
                             "least MIN_S s, one row per rule")
    parser.add_argument("--steady-summary", type=float, metavar="MIN_S",
                        help="instead of the tables: the engine's numerics.stop rule at several "
                             "settings over every coupled run of at least MIN_S s")
    parser.add_argument("--duration-summary", type=float, metavar="MIN_S",
                        help="instead of the tables: per duration T, the median and largest "
                             "change over every coupled run of at least MIN_S s")
    parser.add_argument("--time-step", type=float, metavar="S",
                        help="with --duration-summary: only the runs at this time_step_s")
    parser.add_argument("--plan-rows", nargs=3, metavar=("FAMILY", "NOISE_FLOOR_DB", "FRACTION"),
                        help="with --duration-summary: print the planner's rows for study bed "
                             "FAMILY (engine/accuracy_table.cpp) instead, each error plus the "
                             "bed's noise floor, at FRACTION x the automatic step")
    args = parser.parse_args()
    if args.duration_summary is not None:
        plan_rows = None
        if args.plan_rows:
            plan_rows = (args.plan_rows[0], float(args.plan_rows[1]), float(args.plan_rows[2]))
        duration_summary(args.exports, args.sweep, args.duration_summary,
                         [float(d) for d in args.durations.split(",")], args.time_step, plan_rows)
        return
    if args.steady_summary is not None:
        steady_summary(args.exports, args.sweep, args.steady_summary)
        return
    durations = [float(d) for d in args.durations.split(",")]
    if args.stop_summary is not None:
        stop_summary(args.exports, args.sweep, args.stop_summary)
        return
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
            if args.stop_rules:
                print("\n| stop rule: window (cycles), tolerance | stops at T (s) | "
                      "share of the run | transmissibility_dB | change from full run (dB) |")
                print("|---|---|---|---|---|")
                for cycles, tolerance in STOP_RULES:
                    stop = stop_rule(job, cycles, tolerance)
                    if stop is None:
                        print(f"| {cycles}, {tolerance:g} | not within the run | | | |")
                        continue
                    end, transmissibility = stop
                    print(f"| {cycles}, {tolerance:g} | {end:.4g} | {end / rows[-1][0]:.2f} | "
                          f"{transmissibility:.4f} | {transmissibility - rows[-1][1]:+.4f} |")
    if not found:
        sys.exit("duration_from_series.py: no result with a series in " + ", ".join(args.exports))


if __name__ == "__main__":
    main()
