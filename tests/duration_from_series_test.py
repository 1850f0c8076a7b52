#!/usr/bin/env python3
"""Tests of scripts/duration_from_series.py: a shorter run's answer read from a longer
run's series must be the answer the shorter run gave.

The peer is the engine itself: the accuracy study's committed export
(examples/studies/results/quick.jsonl.gz, sweep study-quick-duration) holds real runs of
the same scene for 0.06, 0.1, 0.2 and 0.3 s. Truncating the 0.3 s run's series at each
shorter duration must give that run's stored transmissibility within 0.005 dB: the series
is sampled every 1 ms where the engine fits 32 samples a cycle (measured: at most
0.0017 dB apart), far below the 0.03-0.3 dB the duration itself changes.
"""
import json
import math
import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scripts"))
import duration_from_series  # noqa: E402
import paper_figures  # noqa: E402

EXPORT = os.path.join(HERE, "..", "examples", "studies", "results", "quick.jsonl.gz")
TOLERANCE_DB = 0.005


class DurationFromSeriesTest(unittest.TestCase):
    def test_a_long_runs_series_gives_each_shorter_runs_answer(self):
        jobs = [j for j in paper_figures.load([EXPORT])["study-quick-duration"] if j.result]
        by_duration = {j.scene["numerics"]["duration_s"]: j for j in jobs}
        longest = by_duration[max(by_duration)]
        shorter = sorted(d for d in by_duration if d < max(by_duration))
        self.assertGreaterEqual(len(shorter), 3, "the sweep holds three shorter runs")
        table = duration_from_series.duration_table(longest, shorter)
        read = {round(end, 6): transmissibility for end, transmissibility, _ in table}
        for d in shorter:
            stored = by_duration[d].result["transmissibility_dB"]
            self.assertIn(round(d, 6), read, f"no window ending at {d} s")
            self.assertAlmostEqual(read[round(d, 6)], stored, delta=TOLERANCE_DB,
                                   msg=f"{d} s: read {read[round(d, 6)]:.4f}, ran {stored:.4f}")
        # The run's own duration: the stored answer of the long run itself.
        self.assertAlmostEqual(table[-1][1], longest.result["transmissibility_dB"],
                               delta=TOLERANCE_DB)
        # The durations do differ by more than the tolerance (the test can tell them apart).
        self.assertGreater(max(read.values()) - min(read.values()), 10 * TOLERANCE_DB)


def synthetic_job(frequency_Hz, envelope, duration_s, sample_s):
    """A job whose series is z1 = envelope(t) cos(2 pi f t), everything else zero."""
    series = []
    n = int(round(duration_s / sample_s))
    for i in range(1, n + 1):
        t = i * sample_s
        series += [t, envelope(t) * math.cos(2 * math.pi * frequency_Hz * t), 0, 0, 0, 0]
    job = {"identity": "synthetic", "parameters": [],
           "scene_json": json.dumps({"excitation": {"frequency_Hz": frequency_Hz},
                                     "numerics": {"steady_state_cycles": 10}})}
    result = {"result_json": json.dumps({"excitation_amplitude_m": 1.0,
                                         "bare_transmissibility_dB": 0.0}), "series": series,
              "wall_time_s": 0}
    return paper_figures.Job(job, result)


class StopRuleTest(unittest.TestCase):
    """stop_rule against a closed form: a response settling as A(t) = 1 + a exp(-t/tau).
    Over a window of whole cycles the fitted amplitude is A's mean over the window,
    M_k = 1 + a (tau/s) exp(-(k-1)s/tau) (1 - exp(-s/tau)) for the window ending at k s,
    so the rule must stop at the first k with (M_(k-1) - M_k) / M_k below the tolerance
    and answer 20 log10(M_k). The tolerance is set halfway (in log) between two windows'
    changes, so the right window is not a matter of rounding."""

    def test_stops_at_the_first_window_that_agrees_with_the_one_before(self):
        f, a, tau, cycles = 100.0, 0.5, 0.08, 10
        s = cycles / f
        mean = lambda k: 1 + a * (tau / s) * math.exp(-(k - 1) * s / tau) * (1 - math.exp(-s / tau))
        change = lambda k: (mean(k - 1) - mean(k)) / mean(k)
        k_stop = 4
        tolerance = math.sqrt(change(k_stop) * change(k_stop - 1))
        job = synthetic_job(f, lambda t: 1 + a * math.exp(-t / tau), 1.0, 1e-4)
        stop = duration_from_series.stop_rule(job, cycles, tolerance)
        self.assertIsNotNone(stop)
        end, transmissibility = stop
        self.assertAlmostEqual(end, k_stop * s, delta=1e-9)
        # The fit weights the envelope by cos^2 over each cycle: within 0.01 dB of the mean.
        self.assertAlmostEqual(transmissibility, 20 * math.log10(mean(k_stop)), delta=0.01)
        # A tolerance no window meets: no stop within the run.
        self.assertIsNone(duration_from_series.stop_rule(job, cycles, 1e-12))



class SteadyStopReplayTest(unittest.TestCase):
    """steady_stop, the replay of the engine's numerics.stop rule (engine/steady_stop.cpp),
    on responses whose window levels are known: the same cases as the engine's own
    tests/steady_stop_test.cpp."""

    def test_a_constant_response_stops_at_the_minimum_duration(self):
        # 100 Hz, 10-cycle windows of 0.1 s: three windows at 0.3 s, the minimum 0.45 s,
        # so the window ending at 0.5 s.
        job = synthetic_job(100.0, lambda t: 1.0, 1.0, 1e-4)
        stop = duration_from_series.steady_stop(job, 0.05, 10, 0.45)
        self.assertIsNotNone(stop)
        self.assertAlmostEqual(stop[0], 0.5, delta=1e-9)
        self.assertAlmostEqual(stop[1], 0.0, delta=0.01)

    def test_a_creep_stops_only_where_its_projection_fits(self):
        # Level 0.2 dB/s: 0.02 dB a window, so three windows agree at 0.05 dB, but
        # 0.2 dB/s x (1.0 s - t) < 0.05 dB only for t > 0.75 s: the window ending at 0.8 s.
        job = synthetic_job(100.0, lambda t: 10 ** (0.2 * t / 20), 1.0, 1e-4)
        stop = duration_from_series.steady_stop(job, 0.05, 10, 0.0)
        self.assertIsNotNone(stop)
        self.assertAlmostEqual(stop[0], 0.8, delta=1e-9)
        # Without the projection (a tolerance the spread meets, horizon ignored) it would
        # have stopped at 0.3 s: the projection is what holds it.
        self.assertIsNone(duration_from_series.steady_stop(job, 0.015, 10, 0.0))


class PlanRowsTest(unittest.TestCase):
    """print_plan_rows, the planner's paper rows (engine/accuracy_table.cpp): per duration,
    the largest change over the runs plus the noise floor. Two closed forms: a constant
    response (no change at any T) and one that doubles at t0 = 0.25 s (20 log10 2 =
    6.0206 dB between a window before t0 and the full run's, none for a window after it).
    The windows are 10 cycles of 230 Hz, 0.0435 s, so the 0.2 s window ends before t0 and
    the 0.4 s window starts after it."""

    def rows(self, runs, durations, floor):
        import contextlib
        import io
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            duration_from_series.print_plan_rows(runs, durations, [1, 2], "paper", floor, 0.9)
        return out.getvalue().splitlines()

    def test_each_row_is_the_largest_change_plus_the_noise_floor(self):
        constant = synthetic_job(230.0, lambda t: 1.0, 0.5, 1e-4)
        doubling = synthetic_job(230.0, lambda t: 1.0 if t < 0.25 else 2.0, 0.5, 1e-4)
        lines = self.rows([constant, doubling], [0.2, 0.4], 0.01)
        self.assertEqual(len(lines), 3, lines)
        first = lines[0].split(", ")
        self.assertEqual(first[0], '      {"dt 0.9 x auto')
        self.assertAlmostEqual(float(first[5]), 20 * math.log10(2) + 0.01, delta=0.002,
                               msg=lines[0])
        self.assertAlmostEqual(float(lines[1].split(", ")[5]), 0.01, delta=0.002, msg=lines[1])
        self.assertIn("StudyBed::paper", lines[0])
        self.assertEqual(lines[2].split()[:6], ["//", "family", "paper", "1", "2", "0.01"])
        # The constant response alone: every row is the noise floor.
        for line in self.rows([constant], [0.2, 0.4], 0.01)[:2]:
            self.assertAlmostEqual(float(line.split(", ")[5]), 0.01, delta=0.002, msg=line)


if __name__ == "__main__":
    unittest.main()
