#!/usr/bin/env python3
"""Tests of the quick bed's design-curve validation on its committed export.

    tests/design_curve_study_test.py GRANUDAMP_BINARY

The export (examples/studies/design-curves/results/quick.jsonl.gz: 26 coupled runs and two
maps of one bed) imported by the real binary into a fresh store; then:
- `validate-map` of the 0.3 s map compares all 26 runs and meets the issue's goal, every
  run within 0.3 dB (issue 36 §3; docs/design-curves.md "The quick bed");
- each error is `predict`'s damping effect for the run's own scene from that map, less the
  stored coupled one (the same closed form: equal to the last printed digit);
- the tables in docs/design-curves.md are what scripts/design_curve_study.py draws from
  this store now, so that the page cannot drift from the data.
"""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.join(HERE, "..")
sys.path.insert(0, os.path.join(TOP, "scripts"))
import design_curve_study  # noqa: E402

EXPORT = os.path.join(TOP, "examples", "studies", "design-curves", "results", "quick.jsonl.gz")
DOC = os.path.join(TOP, "docs", "design-curves.md")
BINARY = None


class QuickBedStudy(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.store = os.path.join(cls.tmp.name, "quick.sqlite")
        subprocess.run([BINARY, "import", EXPORT, "--db", cls.store], check=True, capture_output=True)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def validation(self, map_id):
        out = subprocess.run([BINARY, "validate-map", "--db", self.store, "--map", str(map_id)],
                             check=True, capture_output=True, text=True).stdout
        return json.loads(out)

    def test_the_rig_map_predicts_every_coupled_run_within_the_goal(self):
        v = self.validation(2)
        self.assertEqual(v["runs"], 26)
        self.assertEqual(v["compared"], 26)
        for p in v["points"]:
            self.assertLessEqual(abs(p["error_dB"]), 0.3, p)

    def test_each_error_is_predict_less_the_stored_run(self):
        import sqlite3
        db = sqlite3.connect(self.store)
        map_json, = db.execute("SELECT map_json FROM design_maps WHERE id = 2").fetchone()
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            f.write(map_json)
            map_file = f.name
        try:
            for p in self.validation(2)["points"][::5]:
                scene, = db.execute("SELECT scene_json FROM jobs WHERE id = ?", (p["job_id"],)).fetchone()
                b = design_curve_study.predicted(BINARY, scene, map_file, p["coupled_link_amplitude_m"])
                self.assertEqual(b["damping_effect_dB"], p["predicted_damping_effect_dB"])
                stored, = db.execute(
                    "SELECT value FROM result_scalars WHERE job_id = ? AND name = 'damping_effect_dB'",
                    (p["job_id"],)).fetchone()
                self.assertEqual(p["error_dB"], b["damping_effect_dB"] - stored)
        finally:
            os.unlink(map_file)

    def test_the_page_holds_the_tables_drawn_from_the_export(self):
        drawn = design_curve_study.study(self.store, BINARY, [])
        with open(DOC) as f:
            page = f.read()
        begin, end = "<!-- design-curve-study: begin -->", "<!-- design-curve-study: end -->"
        block = page.split(begin, 1)[1].split(end, 1)[0]
        self.assertEqual(block.strip(), drawn.strip())


if __name__ == "__main__":
    BINARY = os.path.abspath(sys.argv.pop(1))
    unittest.main()
