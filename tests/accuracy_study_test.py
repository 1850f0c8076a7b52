#!/usr/bin/env python3
"""Tests of scripts/accuracy_study.py, the accuracy study's tables and plots (docs/accuracy.md).

    tests/accuracy_study_test.py

On the committed exports (examples/studies/results/quick.jsonl.gz, the quick scene, and
examples/studies/paper/results/paper.jsonl.gz, the paper scene): the paired errors and the
seed-to-seed scatter against the same figures computed here straight from the export's
records; the page block that --doc rewrites; the plots' axes.
"""
import gzip
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TOP = os.path.join(HERE, "..")
SCRIPT = os.path.join(TOP, "scripts", "accuracy_study.py")
QUICK = os.path.join(TOP, "examples", "studies", "results", "quick.jsonl.gz")
PAPER = os.path.join(TOP, "examples", "studies", "paper", "results", "paper.jsonl.gz")
sys.path.insert(0, os.path.join(TOP, "scripts"))
import accuracy_study  # noqa: E402


def raw_jobs(path, sweep_name):
    """(seed, damping_effect_dB) of one sweep's finished jobs, in the export's order, read
    from the export's lines without the script."""
    sweeps, jobs, results = {}, [], {}
    with gzip.open(path, "rt", encoding="utf-8") as f:
        for line in f:
            r = json.loads(line)
            if "sweep" in r:
                sweeps[r["sweep"]["id"]] = r["sweep"]["name"]
            elif "job" in r:
                jobs.append(r["job"])
            elif "result" in r:
                results[r["result"]["identity"]] = json.loads(r["result"]["result_json"])
    out = []
    for j in jobs:
        if sweeps[j["sweep"]] == sweep_name and j["identity"] in results:
            n = json.loads(j["scene_json"])["numerics"]
            r = results[j["identity"]]
            out.append((n["seed"], r["damping_effect_dB"], (n["duration_s"], -r["time_step_s"])))
    return out


def sweep_names(path):
    with gzip.open(path, "rt", encoding="utf-8") as f:
        return {json.loads(line)["sweep"]["name"] for line in f if line.startswith('{"sweep"')}


def raw_effects(path, sweep_name):
    """damping_effect_dB by seed of a reference sweep: of a seed's jobs, the longest run, then
    the smallest step (a sweep redefined to finer settings keeps its earlier jobs); the first
    of equals, in the export's order."""
    best = {}
    for seed, effect, rank in raw_jobs(path, sweep_name):
        if seed not in best or rank > best[seed][1]:
            best[seed] = (effect, rank)
    return {seed: v[0] for seed, v in best.items()}


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)


class TablesTest(unittest.TestCase):
    def test_the_quick_references_scatter_is_the_sample_deviation_of_its_seeds(self):
        # The printed scatter is stdev over the reference's seeds, to the 3 digits printed.
        ref = raw_effects(QUICK, "study-quick-reference")
        self.assertGreaterEqual(len(ref), 5, "the reference runs over at least five packings")
        text = run(QUICK, "--scene", "quick").stdout
        printed = float(re.search(r"over the (\d+) packings of the `reference` sweep\) ([0-9.]+) dB",
                                  text).group(2))
        self.assertAlmostEqual(printed, statistics.stdev(ref.values()), delta=5e-4)

    def test_every_knob_error_is_paired_with_the_reference_of_its_seed(self):
        # Each row's error is |D(knob job) - D(reference, same seed)|, to the 3 digits printed.
        ref = raw_effects(PAPER, "study-paper_1p45kg-reference")[1]
        knob = raw_jobs(PAPER, "study-paper_1p45kg-granule-size")
        self.assertTrue(knob, "the paper scene's granule-size knob has results in the export")
        text = run(PAPER, "--scene", "paper_1p45kg").stdout
        # The label is the swept diameter, then what the sweep sets differently (its step).
        rows = re.findall(r"^\| diameter_m = [0-9.]+(?:, [^|]+)? \| 1 \| ([-0-9.]+) \| ([0-9.]+) \|",
                          text, re.M)
        self.assertEqual(len(rows), len(knob))
        for effect, error in rows:  # the knob's jobs are all seed 1
            self.assertAlmostEqual(float(error), abs(float(effect) - ref), delta=1.5e-3)

    def test_a_lattice_reference_says_it_has_no_scatter(self):
        text = run(PAPER, "--scene", "paper").stdout
        self.assertIn("no seed-to-seed scatter in this export", text)


class LabelTest(unittest.TestCase):
    """A knob's label names every scene field that differs from its reference (seed aside):
    the swept value, then what the sweep sets besides it, so that a knob measured at the
    automatic step does not read as if only its axis had changed."""

    @staticmethod
    def job(numerics, granules, axes=(), parameters=()):
        job = {"scene_json": json.dumps({"numerics": numerics, "granules": granules}),
               "parameters": [list(p) for p in parameters]}
        return accuracy_study.Job("study-x-knob", set(axes), job, None)

    def test_the_swept_value_comes_first_then_what_the_sweep_sets(self):
        ref = self.job({"seed": 1, "time_step_s": 2e-7}, {"youngs_modulus_Pa": 1.4e10})
        knob = self.job({"seed": 3, "time_step_s": "auto"}, {"youngs_modulus_Pa": 1.4e9},
                        axes=["granules.youngs_modulus_Pa"],
                        parameters=[("granules.youngs_modulus_Pa", 1.4e9)])
        self.assertEqual(knob.knob_against(ref), "youngs_modulus_Pa = 1.4e+09, time_step_s = auto")

    def test_a_set_knob_is_named_by_its_field_and_the_reference_by_none(self):
        ref = self.job({"seed": 1, "integrator": "velocity-verlet"}, {"diameter_m": 0.003})
        knob = self.job({"seed": 1, "integrator": "symplectic-euler"}, {"diameter_m": 0.003})
        self.assertEqual(knob.knob_against(ref), "integrator = symplectic-euler")
        self.assertEqual(ref.knob_against(ref), "(reference settings)")
        self.assertEqual(knob.knob_against(None), "(reference settings)")


class DocBlockTest(unittest.TestCase):
    def test_the_block_is_rewritten_and_the_rest_kept_byte_for_byte(self):
        head, tail = "# Page\n\nwritten by hand\n", "\nafter, by hand\n"
        with tempfile.TemporaryDirectory() as d:
            page = os.path.join(d, "page.md")
            with open(page, "w", encoding="utf-8") as f:
                f.write(head + "<!-- paper-knobs -->\nold tables\n<!-- /paper-knobs -->" + tail)
            r = run(PAPER, "--scene", "paper", "--doc", page)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(page, encoding="utf-8") as f:
                doc = f.read()
            self.assertTrue(doc.startswith(head + "<!-- paper-knobs -->\n"))
            self.assertTrue(doc.endswith("<!-- /paper-knobs -->" + tail))
            self.assertNotIn("old tables", doc)
            self.assertIn("#### Scene `paper`: reference", doc)  # one heading level down
            # Run twice, the page is the same: the block replaces itself.
            run(PAPER, "--scene", "paper", "--doc", page)
            with open(page, encoding="utf-8") as f:
                self.assertEqual(f.read(), doc)

    def test_a_page_without_the_block_is_refused_and_left_alone(self):
        with tempfile.TemporaryDirectory() as d:
            page = os.path.join(d, "page.md")
            with open(page, "w", encoding="utf-8") as f:
                f.write("no block here\n")
            r = run(PAPER, "--scene", "paper", "--doc", page, "--block", "nothing")
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("<!-- nothing -->", r.stderr)
            with open(page, encoding="utf-8") as f:
                self.assertEqual(f.read(), "no block here\n")


class PlotTest(unittest.TestCase):
    def y_ticks(self, svg):
        # The y-axis tick labels: right-aligned texts at x = L - 6 = 64.
        return [float(v) for v in re.findall(r'<text x="64" y="[0-9.]+" text-anchor="end">([0-9.e-]+)<', svg)]

    def test_the_error_axis_has_two_to_seven_ticks_at_every_scale(self):
        # Ticks are 1, 2 or 5 x a power of ten and cover 0 to the largest error; at most
        # 7 labels for any largest error (the quick plot once had 37).
        for top in (0.01 * 1.1 ** k for k in range(60)):  # 0.01 to 2.8 dB, 10 % apart
            points = [(1e8, top, "a", 0.5), (2e8, top / 3, "b", 1.0), (4e8, 0.0, "ref", 1.0)]
            ticks = self.y_ticks(accuracy_study.svg_plot(points, None, "t"))
            self.assertTrue(2 <= len(ticks) <= 7, (top, ticks))
            self.assertEqual(ticks[0], 0.0)
            self.assertLessEqual(ticks[-1], top * 1.1 + 1e-12)

    def test_the_combined_plot_puts_every_reference_at_relative_cost_one(self):
        with tempfile.TemporaryDirectory() as d:
            svg = os.path.join(d, "p.svg")
            r = run(PAPER, "--scene", "paper", "--scene", "paper_1p45kg", "--svg-combined", svg)
            self.assertEqual(r.returncode, 0, r.stderr)
            with open(svg, encoding="utf-8") as f:
                text = f.read()
            # Every knob sweep of the two scenes: study-<scene>-<knob>, <knob> not "reference".
            knobs = sum(len(raw_jobs(PAPER, name)) for name in sweep_names(PAPER)
                        if name.split("-")[1] in ("paper", "paper_1p45kg")
                        and name.startswith("study-") and not name.endswith("-reference"))
            self.assertGreaterEqual(knobs, 2)
            # One point per knob job and one for the references (drawn once).
            self.assertEqual(text.count("<circle"), knobs + 1)
            self.assertIn("the references", text)
            self.assertIn("relative to the scene's reference", text)


if __name__ == "__main__":
    unittest.main()
