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


if __name__ == "__main__":
    unittest.main()
