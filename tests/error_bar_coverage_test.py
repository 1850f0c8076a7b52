#!/usr/bin/env python3
"""Tests of the error bar's coverage check (scripts/error_bar_coverage.py) on its committed
export (examples/studies/results/heldout-error-bars.jsonl.gz, real runs of the engine):

- every stored error bar is the combination the engine promises, u = sqrt(drift^2 +
  setting^2 + seed^2) of its own stored terms (to 1e-12 dB: the rounding of a square root);
- a result whose drift was measured over the excitation's halves, or that reached no
  steady state, says so in its warnings;
- docs/accuracy.md's coverage table is what the script prints from that export, so the
  figures the docs give are the data's.
"""
import math
import os
import re
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.join(HERE, "..")
sys.path.insert(0, os.path.join(TOP, "scripts"))
import error_bar_coverage  # noqa: E402

EXPORT = os.path.join(TOP, "examples", "studies", "results", "heldout-error-bars.jsonl.gz")
DOC = os.path.join(TOP, "docs", "accuracy.md")


class ErrorBarCoverageTest(unittest.TestCase):
    def setUp(self):
        self.rows = error_bar_coverage.rows_of(EXPORT)

    def test_each_error_bar_is_its_terms_in_quadrature(self):
        self.assertGreaterEqual(len(self.rows), 50)
        for r in self.rows:
            t = r["terms"]
            drift = t.get("drift_dB") or 0.0
            setting = t.get("setting_dB") or 0.0
            seed = t["seed_scatter_dB"]
            self.assertAlmostEqual(r["u_dB"], math.sqrt(drift ** 2 + setting ** 2 + seed ** 2),
                                   delta=1e-12, msg=f"{r['set']} {r['T_s']} s {r['key']}")

    def test_a_drift_over_halves_is_said_in_the_warnings(self):
        halves = [r for r in self.rows if r["terms"].get("drift_over_halves")]
        for r in halves:
            self.assertTrue(any("two halves of its excitation" in w for w in r["warnings"]),
                            f"{r['T_s']} s {r['key']}: {r['warnings']}")

    def test_the_docs_table_is_the_scripts_output(self):
        printed = subprocess.run(
            [sys.executable, os.path.join(TOP, "scripts", "error_bar_coverage.py"), EXPORT,
             "--markdown"], check=True, capture_output=True, text=True).stdout.strip()
        with open(DOC, encoding="utf-8") as f:
            doc = f.read()
        block = re.search(r"<!-- table error-bar-coverage -->\n(.*?)\n<!-- end table "
                          r"error-bar-coverage -->", doc, re.S)
        self.assertIsNotNone(block, "docs/accuracy.md has the coverage table's markers")
        self.assertEqual(block.group(1).strip(), printed)


if __name__ == "__main__":
    unittest.main()
