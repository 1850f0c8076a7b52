#!/usr/bin/env python3
"""Tests of scripts/paper_figures.py, the redraw of docs/paper.md from exports.

    tests/paper_figures_test.py GRANUDAMP_BINARY

The fit and the time windows against closed forms; then a real sweep named like the
paper's central job (a small, short version of it) run by the real binary, exported,
and drawn: the drawn values must be the stored ones, in the figure tables and in the
prose sections' tables alike.
"""
import cmath
import copy
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "scripts"))
import paper_figures  # noqa: E402

BINARY = None


def sampled(n, dt_s, row):
    """A flattened series of n samples every dt_s: t, then row(t)'s z1, z2, floor, ceiling, wall."""
    flat = []
    for k in range(n):
        flat += [k * dt_s] + row(k * dt_s)
    return flat


def job_of_series(flat, frequency_Hz):
    """A job with no result, only a series (t, z1, z2, floor, ceiling, wall flattened) driven
    at frequency_Hz: what the series readers of paper_figures.py see."""
    return paper_figures.Job({"identity": "x", "parameters": [],
                              "scene_json": json.dumps({"excitation": {"frequency_Hz": frequency_Hz}})},
                             {"result_json": "{}", "series": flat, "wall_time_s": 0})


class FitTest(unittest.TestCase):
    def test_the_fit_recovers_a_sinusoid_with_an_offset(self):
        # Closed form: y = a cos(wt) + b sin(wt) + c sampled over 3 whole cycles; the
        # least-squares amplitude is sqrt(a^2 + b^2) to rounding (1e-9 relative).
        omega = 2 * math.pi * 230
        t = [k * 1e-4 for k in range(131)]
        y = [3e-6 * math.cos(omega * x) - 4e-6 * math.sin(omega * x) + 7e-6 for x in t]
        self.assertAlmostEqual(paper_figures.fit_sinusoid(t, y, omega) / 5e-6, 1.0, delta=1e-9)

    def test_windows_follow_a_growing_amplitude(self):
        # z1 with amplitude A(t) = 1 um + 10 um/s * t; a 10-cycle window ending at t fits the
        # mean amplitude over the window, A(t - 5 cycles), to within 1 % (the linear growth
        # leaks little into the fundamental over whole cycles).
        f = 230.0
        omega = 2 * math.pi * f
        t = [k * 1e-4 for k in range(3001)]
        flat = []
        for x in t:
            flat += [x, (1e-6 + 1e-5 * x) * math.sin(omega * x), 0.5e-6 * math.sin(omega * x),
                     2.0 * math.cos(omega * x), 0.0, 1.0 * math.cos(omega * x)]
        job = job_of_series(flat, f)
        w = paper_figures.windowed(job, 10, [0.1, 0.2, 0.3])
        self.assertEqual(sorted(w), [0.1, 0.2, 0.3])
        for end, v in w.items():
            expected = 1e-6 + 1e-5 * (end - 5 / f)
            self.assertAlmostEqual(v["Z1"] / expected, 1.0, delta=0.01)
            self.assertAlmostEqual(v["Z2"] / 0.5e-6, 1.0, delta=1e-6)
            # Floor and wall in phase: the total's amplitude is their sum, 3 N.
            self.assertAlmostEqual(v["total"], 3.0, delta=1e-6)
        # A window reaching back before the excitation began is left out.
        self.assertNotIn(0.02, paper_figures.windowed(job, 10, [0.02]))


class EndCapContactTest(unittest.TestCase):
    def test_a_cap_that_touches_on_the_push_only_is_in_contact_half_the_time(self):
        # Closed form: a floor that pushes on the link only in the half cycle where
        # cos(wt) > 0 (a granule striking it and leaving) carries force at half the samples
        # of the last 10 cycles, with a mean of 2 N x 1/pi; a ceiling squeezed by a steady
        # 1 N with a ripple never lets go. 10 cycles at 230 Hz hold 435 samples of 1e-5 s,
        # so the shares and means are the continuous ones to within a sample: 0.01.
        f = 230.0
        omega = 2 * math.pi * f
        def row(x):
            c = math.cos(omega * x)
            return [0.0, 0.0, 2.0 * c if c > 0 else 0.0, 1.0 + 0.5 * c, 0.0]
        job = job_of_series(sampled(20001, 1e-5, row), f)
        caps = paper_figures.end_cap_contact(job)
        self.assertAlmostEqual(caps["floor"]["in_contact"], 0.5, delta=0.01)
        self.assertAlmostEqual(caps["floor"]["mean_N"], 2.0 / math.pi, delta=0.01)
        self.assertEqual(caps["ceiling"]["in_contact"], 1.0)
        self.assertAlmostEqual(caps["ceiling"]["mean_N"], 1.0, delta=0.01)


class PeakToPeakTest(unittest.TestCase):
    def test_the_swing_of_a_sinusoid_is_twice_its_amplitude_and_a_spike_widens_it(self):
        # Closed form: a total force 3 N cos(wt) + 1 N (split over floor and bore wall) swings
        # 6 N in every cycle; sampled every 1e-5 s (435 samples in 10 cycles at 230 Hz) the
        # sampled extremes miss the true ones by at most 1 - cos(w dt / 2) of 3 N, 4e-5 N.
        # One sample struck to +10 N in one cycle of the ten moves that cycle's swing only,
        # so the median stays 6 N; the fundamental's amplitude stays near 3 N, half of it.
        f = 230.0
        omega = 2 * math.pi * f
        def row(x):
            force = 10.0 if abs(x - 0.19) < 1e-9 else 3.0 * math.cos(omega * x) + 1.0
            return [0.0, 0.0, 0.4 * force, 0.0, 0.6 * force]
        job = job_of_series(sampled(20001, 1e-5, row), f)
        self.assertAlmostEqual(paper_figures.peak_to_peak_N(job, 0.2), 6.0, delta=1e-4)
        # The struck cycle alone: its swing runs from -2 N to the spike's 10 N.
        t_spike = 0.19
        one = paper_figures.peak_to_peak_N(job, t_spike + 0.5 / f, cycles=1)
        self.assertAlmostEqual(one, 12.0, delta=1e-3)
        # A window reaching back before the series begins is refused.
        self.assertIsNone(paper_figures.peak_to_peak_N(job, 0.02))


class ApparentMassTest(unittest.TestCase):
    def test_a_bed_of_known_mass_and_loss_is_recovered(self):
        # Closed form: z1 = A cos(wt) and a force on the link F(t) = w^2 A (m_r cos(wt) +
        # m_d sin(wt)), split over floor, ceiling and bore wall: the apparent mass is
        # m_r - i m_d, and the power the link gives the bed is w^3 A^2 m_d / 2. Exact
        # sinusoids, so the least-squares fit recovers them to rounding (1e-9 relative).
        f, A, m_r, m_d = 230.0, 3e-6, 0.6, 0.4
        omega = 2 * math.pi * f
        flat = []
        for k in range(1001):
            x = k * 1e-4
            force = omega ** 2 * A * (m_r * math.cos(omega * x) + m_d * math.sin(omega * x))
            flat += [x, A * math.cos(omega * x), 0.0, 0.5 * force, 0.2 * force, 0.3 * force]
        job = job_of_series(flat, f)
        m = paper_figures.apparent_mass(job)
        self.assertAlmostEqual(m["in_phase_kg"] / m_r, 1.0, delta=1e-9)
        self.assertAlmostEqual(m["dissipative_kg"] / m_d, 1.0, delta=1e-9)
        self.assertAlmostEqual(m["power_W"] / (0.5 * omega ** 3 * A ** 2 * m_d), 1.0, delta=1e-9)


class LinkClosedFormTest(unittest.TestCase):
    def test_a_bed_acting_through_the_link_is_rebuilt_and_split(self):
        # Closed form: a calibrated link (examples/scenes/paper-calibrated.json) carrying a
        # bed of apparent mass m = 0.6 - 0.4i kg responds with Z1 / Z2 = (k + icw) /
        # (k + icw - (m0 + m) w^2), and the bed pushes on it with F = m w^2 Z1. A series of
        # exact sinusoids of that response gives back m, so the D rebuilt from it is the
        # series' own |Z1| / |Z2| against the bare closed form, to rounding (1e-9 dB). The
        # dissipative part alone damps the link (a positive D at its resonance, 230 Hz),
        # the in-phase part alone detunes it (positive too there: heavier is lower).
        link = {"model": "base-excited", "mass_kg": 18.0, "stiffness_N_per_m": 3.76e7,
                "damping_Ns_per_m": 2676.485}
        f, m = 230.0, complex(0.6, -0.4)
        omega = 2 * math.pi * f
        elastic = complex(link["stiffness_N_per_m"], link["damping_Ns_per_m"] * omega)
        Z2 = 5e-7
        Z1 = elastic * Z2 / (elastic - (link["mass_kg"] + m) * omega ** 2)
        F = m * omega ** 2 * Z1
        flat = []
        for k in range(1001):
            x = k * 1e-4
            wave = complex(math.cos(omega * x), math.sin(omega * x))
            flat += [x, (Z1 * wave).real, Z2 * math.cos(omega * x), 0.0, 0.0, (F * wave).real]
        scene = {"excitation": {"frequency_Hz": f}, "link": link}
        job = paper_figures.Job({"identity": "x", "scene_json": json.dumps(scene), "parameters": []},
                                {"result_json": "{}", "series": flat, "wall_time_s": 0})
        bare_dB = paper_figures.link_transmissibility_dB(job, 0.0)
        self.assertAlmostEqual(bare_dB, 19.8, delta=1e-4)  # the calibration (docs/model.md)
        split = paper_figures.mass_and_dissipation_dB(job, paper_figures.apparent_mass(job))
        measured_dB = bare_dB - 20 * math.log10(abs(Z1) / Z2)
        self.assertAlmostEqual(split["rebuilt"], measured_dB, delta=1e-9)
        self.assertGreater(split["dissipation"], 0.5)
        self.assertGreater(split["mass"], 0.0)
        # The two-isolator form (eq. (1) as printed) with k/2 and c/2 per isolator: the
        # variant scene's 19.80 dB bare (examples/scenes/paper-two-isolator.json).
        job.scene["link"] = dict(link, model="two-isolator", stiffness_N_per_m=1.88e7,
                                 damping_Ns_per_m=666.476)
        self.assertAlmostEqual(paper_figures.link_transmissibility_dB(job, 0.0), 19.80, delta=1e-3)
        # The prescribed rig has no link to carry a mass.
        job.scene["link"] = dict(link, model="prescribed")
        self.assertIsNone(paper_figures.link_transmissibility_dB(job, 0.0))

    def test_the_committed_export_is_rebuilt_from_its_series(self):
        # Every job of the committed paper export with a series: the D its bed's apparent
        # mass gives through the link's closed form is the D the engine measured, within
        # 0.05 dB. Both fit the last 10 drive cycles (numerics.steady_state_cycles), the
        # engine every step, the series every output.sample_interval_s; the 43 jobs of
        # 2026-12-23 differ by at most 0.013 dB. A force series out of step with the link's
        # motion, or of the wrong sign, would miss by the dissipative part (0.5-3.5 dB).
        # The link's closed form here is the engine's, to rounding (1e-9 dB).
        export = os.path.join(HERE, "..", "examples", "studies", "paper", "results", "paper.jsonl.gz")
        checked = 0
        rigs = 0
        for jobs in paper_figures.load([export]).values():
            for j in jobs:
                if not (j.result and j.series):
                    continue
                if j.scene["link"].get("model") == "prescribed":
                    # The rig has no link to close the loop with: the apparent mass read from
                    # its series is the one the engine measured, within 0.5 % (the same last
                    # 10 cycles, fitted every step and every 1e-4 s; measured 0.07 % at most).
                    m = paper_figures.apparent_mass(j)
                    engine = cmath.rect(j.value("apparent_mass_kg"),
                                        math.radians(j.value("apparent_mass_phase_deg")))
                    self.assertLess(abs(complex(m["in_phase_kg"], -m["dissipative_kg"]) - engine),
                                    0.005 * abs(engine), msg=j.identity)
                    rigs += 1
                    continue
                self.assertAlmostEqual(paper_figures.link_transmissibility_dB(j, 0.0),
                                       j.value("bare_transmissibility_dB"), delta=1e-9)
                self.assertAlmostEqual(paper_figures.link_transmissibility_dB(j, j.value("granule_mass_kg")),
                                       j.value("rigid_mass_transmissibility_dB"), delta=1e-9)
                split = paper_figures.mass_and_dissipation_dB(j, paper_figures.apparent_mass(j))
                self.assertAlmostEqual(split["rebuilt"], j.value("damping_effect_dB"), delta=0.05,
                                       msg=j.identity)
                checked += 1
        self.assertGreaterEqual(checked, 43)
        self.assertGreaterEqual(rigs, 2)


    def test_a_bed_measured_under_one_link_predicts_it_under_another(self):
        # The design-curve fast path on the committed export: the bed's apparent mass from its
        # base-excited coupled runs (one amplitude, or Fig. 13's three where the bed has
        # them), as a map linear in ln A with the amplitude solved self-consistently, through
        # the two-isolator link's closed form, against the two-isolator coupled run of the
        # same bed at the same excitation. Tolerance 0.3 dB: issue 36's goal for the fast
        # path. The mass of one amplitude alone misses the central bed by 0.31 dB (the link
        # moves it 26 % less): the map over amplitude is what the fast path uses.
        export = os.path.join(HERE, "..", "examples", "studies", "paper", "results", "paper.jsonl.gz")
        rows = paper_figures.link_prediction_rows(paper_figures.load([export]))
        self.assertGreaterEqual(len(rows), 2)
        for variant, baseline, alone, mapped, count in rows:
            self.assertEqual(variant.scene["link"]["model"], "two-isolator")
            self.assertNotEqual(baseline.scene["link"].get("model", "base-excited"), "two-isolator")
            self.assertAlmostEqual(mapped[0], variant.value("damping_effect_dB"), delta=0.3,
                                   msg=variant.identity)
            # The amplitude the fixed point finds is the run's, within the map's resolution
            # between its points (10 %).
            self.assertAlmostEqual(mapped[1] / variant.value("link_amplitude_m"), 1.0, delta=0.1)

    def test_a_window_of_the_series_at_the_runs_end_gives_the_runs_own_figures(self):
        # at_time, which sets the pressed beds (0.3 s runs) beside the central job at 0.3 s
        # of its series: at each job's own end it must give the engine's D and total force
        # amplitude. Tolerances: D within 0.01 dB and the force within 2 % (the series'
        # 1e-4 s samples against the engine's 64 a period; the committed jobs agree to
        # 1e-5 dB and 0.2 %).
        export = os.path.join(HERE, "..", "examples", "studies", "paper", "results", "paper.jsonl.gz")
        by_sweep = paper_figures.load([export])
        checked = 0
        for name in (paper_figures.CENTRAL, paper_figures.PRESSED):
            for j in by_sweep.get(name, []):
                if not (j.result and j.series):
                    continue
                end = j.columns()[0][-1]
                w = paper_figures.at_time(j, end)
                self.assertAlmostEqual(w["D"], j.value("damping_effect_dB"), delta=0.01, msg=j.identity)
                self.assertAlmostEqual(w["total_N"] / j.value("contact_force_amplitude_N")["total"],
                                       1.0, delta=0.02, msg=j.identity)
                checked += 1
        self.assertGreaterEqual(checked, 3)


@unittest.skipIf(BINARY is None and len(sys.argv) < 2, "needs the granudamp binary")
class ExportTest(unittest.TestCase):
    def test_a_real_export_is_drawn_with_its_stored_values(self):
        quick = os.path.join(HERE, "..", "examples", "scenes", "quick.json")
        with tempfile.TemporaryDirectory() as tmp:
            sweep = {"name": "paper-00-central", "scene": quick,
                     "set": {"granules.mass_kg": 0.1, "numerics.duration_s": 0.06,
                             "numerics.settle_max_s": 0.02, "numerics.steady_state_cycles": 5,
                             "output.sample_interval_s": 1e-4}}
            path = os.path.join(tmp, "central.json")
            with open(path, "w") as f:
                json.dump(sweep, f)
            # Fig. 12's second bed: the same tiny job poured, at a mass no figure plans.
            poured = dict(sweep, name="paper-fig12-mass-poured",
                          axes=[{"path": "granules.mass_kg", "values": [0.05]}],
                          set=dict(sweep["set"], **{"granules.packing": "poured"}))
            del poured["set"]["granules.mass_kg"]
            poured_path = os.path.join(tmp, "poured.json")
            with open(poured_path, "w") as f:
                json.dump(poured, f)
            db = os.path.join(tmp, "paper.sqlite")
            export = os.path.join(tmp, "paper.jsonl.gz")
            for p in (path, poured_path):
                subprocess.run([BINARY, "sweep", p, "--db", db, "--workers", "1", "--threads-per-job", "1"],
                               check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            subprocess.run([BINARY, "export", "--db", db, "--out", export], check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            by_sweep = paper_figures.load([export])
            [job] = by_sweep["paper-00-central"]
            result = job.result
            # The series window ending at the run's end against the engine's own fit over its
            # last 5 cycles: the engine fits every step, the series holds every 1e-4 s, so
            # the two fits see the same sinusoid sampled differently: 1 %.
            end = max(job.columns()[0])
            w = paper_figures.windowed(job, 5, [end])[end]
            self.assertAlmostEqual(w["Z1"] / result["link_amplitude_m"], 1.0, delta=0.01)
            svg_dir = os.path.join(tmp, "svg")
            os.mkdir(svg_dir)
            studies = os.path.join(HERE, "..", "examples", "studies", "paper")
            text = "\n".join(paper_figures.render(by_sweep, svg_dir, studies))
            # The central job is the 2.9 kg row of Fig. 12 and the 230 Hz row of Fig. 11,
            # printed with the stored values to two decimals.
            row = (f"| 230 | {result['transmissibility_dB']:.2f} | 15.2 | {result['damping_effect_dB']:.2f} | 4.6 |")
            self.assertIn(row, text)
            self.assertTrue(os.path.exists(os.path.join(svg_dir, "fig08-force.svg")))
            # Fig. 8's row at 0.05 s: the bore wall's share of the summed amplitudes of the
            # 10 cycles ending there (the paper's "bottom of the link"), not an end cap's.
            v = paper_figures.windowed(job, 10, [0.05])[0.05]
            self.assertIn(f"| 0.05 | {v['total']:.2f} | - | {v['floor']:.2f} | {v['ceiling']:.2f} | {v['wall']:.2f} | "
                          f"{v['wall'] / (v['floor'] + v['ceiling'] + v['wall']):.2f} |", text)
            # Every other point of the figures' sweep files is still missing, and said so:
            # Fig. 11 asks for 8 frequencies (examples/studies/paper/fig11-frequency.json).
            self.assertIn("| 170 | not run |", text)
            self.assertIn("**7 of 8 jobs not run yet**", text)
            # The poured job is a row of Fig. 12 of its own, its values in the poured columns;
            # the 2.9 kg row has no poured counterpart ("-"), and the poured sweep's three
            # planned masses (examples/studies/paper/fig12-mass-poured.json) are missing, and
            # said so.
            [q] = by_sweep["paper-fig12-mass-poured"]
            self.assertIn(f"| 0.05 | not run | - | not run | - | | | {q.result['damping_effect_dB']:.2f} | "
                          f"{q.result['dissipative_damping_effect_dB']:.2f} | | |", text)
            self.assertIn("| 2.9 | not run | 15.2 | not run | 4.6 | | | - | | | |", text)
            self.assertIn("| 0.75 | not run | - | not run | - | | | not run | | | |", text)
            self.assertIn("**3 of 4 poured jobs not run yet**", text)
            # Both jobs have a series, so both are rows of the apparent-mass table, with
            # their stored damping effect.
            accel = (2 * math.pi * 230) ** 2 * result["link_amplitude_m"]
            self.assertIn(f"| 00-central | lattice | 0.10 | {accel:.2f} | {result['damping_effect_dB']:.2f} |", text)
            self.assertIn(f"| fig12-mass-poured (mass_kg 0.05) | poured | ", text)

            # The progress line counts the figures' points from their sweep files
            # (examples/studies/paper/): Figs. 11-16 plan 8, 4, 3, 3, 6 and 5 points with the
            # central one, Fig. 12's poured sweep 3 masses. Here the central job (one point
            # of each figure, and in Fig. 12 a fifth mass: it holds 0.1 kg, not 2.9) and the
            # poured 0.05 kg job (a fourth poured point) have run: 7 of 34, and each
            # figure's missing values are named.
            self.assertIn("**Progress: 7 of the swept figures' 34 points have run**", text)
            self.assertIn("fig16-mu1 (0, 0.15, 0.6, 0.9)", text)
            self.assertIn("fig12-mass-poured (0.75, 1.45, 2.175)", text)

            # The prose table of Fig. 16 (mechanism_table): the central job is its mu1 row,
            # each cell the stored value to its printed digits, the friction limit from
            # the scene's own mu1; the 0.15 point has no job and says so.
            mu1 = job.scene["granules"]["friction_wall"]
            force, energy = result["contact_force_amplitude_N"], result["energy"]
            m = paper_figures.apparent_mass(job)
            split = paper_figures.mass_and_dissipation_dB(job, m)
            table = "\n".join(paper_figures.mechanism_table("fig16-mu1", by_sweep, studies))
            self.assertIn(
                f"| {mu1:g} | {result['granule_count']:,} | {result['granule_mass_kg']:.2f} | {result['transmissibility_dB']:.2f} | 15.2 | "
                f"{result['damping_effect_dB']:.2f} | 4.6 | {result['rigid_mass_damping_effect_dB']:.2f} | "
                f"{accel:.2f} | {accel / (mu1 * 9.81):.1f} | {m['in_phase_kg'] / result['granule_mass_kg']:.2f} | "
                f"{m['dissipative_kg']:.2f} | {m['power_W'] * 1e3:.1f} | "
                f"{split['mass']:.2f} / {split['dissipation']:.2f} | "
                f"{force['wall']:.2f} / {force['floor']:.2f} + {force['ceiling']:.2f} | "
                f"{energy['dissipated_friction_J'] * 1e3:.2f} / {energy['dissipated_normal_J'] * 1e3:.2f} | "
                f"{job.wall_time_s:,.0f} |", table)
            self.assertIn("| 0.15 | not run | | | 15.7 | | 4.1 |", table)
            # Where the bare link's transmissibility differs from row to row (Fig. 11's
            # frequencies) it gets a column after the paper's T: here the central job and a
            # copy of it given to Fig. 11 at 170 Hz with another bare value; a row not run
            # keeps the columns in place. Fig. 16's rows share one bare value: no column.
            # At 170 Hz the paper gives no D, only its sign in the text: "> 0 (text)".
            at_170 = copy.copy(job)
            at_170.parameters = {"excitation.frequency_Hz": 170}
            at_170.result = dict(result, bare_transmissibility_dB=result["bare_transmissibility_dB"] - 10)
            fig11 = "\n".join(paper_figures.mechanism_table(
                "fig11-frequency", dict(by_sweep, **{"paper-fig11-frequency": [at_170]}), studies))
            self.assertIn("| T ours (dB) | T paper (dB) | T bare (dB) | D ours (dB) |", fig11)
            self.assertIn(f"| 170 | {result['granule_count']:,} | {result['granule_mass_kg']:.2f} | "
                          f"{result['transmissibility_dB']:.2f} | - | {result['bare_transmissibility_dB'] - 10:.2f} | "
                          f"{result['damping_effect_dB']:.2f} | > 0 (text) |", fig11)
            self.assertIn(f"| 230 | {result['granule_count']:,} | {result['granule_mass_kg']:.2f} | "
                          f"{result['transmissibility_dB']:.2f} | 15.2 | {result['bare_transmissibility_dB']:.2f} | "
                          f"{result['damping_effect_dB']:.2f} | 4.6 |", fig11)
            header_cells = fig11.splitlines()[0].count("|")
            [not_run] = [r for r in fig11.splitlines() if r.startswith("| 190 |")]
            self.assertEqual(not_run.count("|"), header_cells)
            self.assertNotIn("T bare", table)
            # Fig. 12's poured sweep has a table of its own: the 0.05 kg job with its stored
            # damping effect, the three planned masses not run.
            poured_table = "\n".join(paper_figures.mechanism_table("fig12-mass-poured", by_sweep, studies))
            self.assertIn(f"| 0.05 | {q.result['granule_count']:,} | {q.result['granule_mass_kg']:.2f} | "
                          f"{q.result['transmissibility_dB']:.2f} | - | {q.result['damping_effect_dB']:.2f} |",
                          poured_table)
            self.assertIn("| 0.75 | not run |", poured_table)

            # The central job's table: its stored values beside the paper's central point,
            # the bore wall's share of the summed force amplitudes (the paper's "bottom of
            # the link"), and the end caps'.
            central_table = "\n".join(paper_figures.central_table(by_sweep))
            self.assertIn(f"| damping effect D (dB) | **{result['damping_effect_dB']:.2f}** | 4.6 |", central_table)
            self.assertIn(f"| transmissibility T (dB) | {result['transmissibility_dB']:.2f} | 15.2 |", central_table)
            summed = force["floor"] + force["ceiling"] + force["wall"]
            self.assertIn(f"| share of the force on the bottom of the link (the bore wall) | "
                          f"{force['wall'] / summed:.2f} ({force['wall']:.1f} N of the summed {summed:.1f} N; "
                          f"the end caps {force['floor'] / summed:.2f} and {force['ceiling'] / summed:.2f}) | "
                          f"more than half |", central_table)

            # The measured cost table: each sweep's finished jobs with their own step counts
            # and wall times; a job that a later sweep shares (here the central job, given
            # to a third sweep as a reused job would be) is counted in the first sweep that
            # holds it only, and once in "all".
            shared = dict(by_sweep, **{"paper-fig14-length": by_sweep["paper-00-central"]})
            cost = "\n".join(paper_figures.cost_table(shared))
            steps = [r["granule_count"] * r["steps"] for r in (result, q.result)]
            # Both ran on one thread: their core-hours are their wall time.
            self.assertIn(f"| 00-central | 1 | 1 | 1 | {steps[0]:.2e} | {job.wall_time_s / 3600:.2f} | "
                          f"{job.wall_time_s / 3600:.2f} | {result['particle_steps_per_s']:.2e} |", cost)
            self.assertIn(f"| fig12-mass-poured | 1 | 1 | 1 | {steps[1]:.2e} |", cost)
            self.assertIn("| fig14-length | 1 | 1 | 0 | - | - | - | - |", cost)
            self.assertIn(f"| all | 2 | 2 | 2 | {sum(steps):.2e} | "
                          f"{(job.wall_time_s + q.wall_time_s) / 3600:.2f} |", cost)
            # A job on two threads costs twice its wall time in core-hours: a copy of the
            # central job's result marked so, with a wall time of 1.25 h (the tiny job's own
            # would print 0.00 h either way).
            on_two = copy.copy(job)
            on_two.result = dict(result, threads=2)
            on_two.wall_time_s = 1.25 * 3600
            cost = "\n".join(paper_figures.cost_table({"paper-00-central": [on_two]}))
            self.assertIn(f"| 00-central | 1 | 1 | 1 | {steps[0]:.2e} | 1.25 | 2.50 |", cost)
            self.assertIn("wall times on 2 threads, summed", cost)

            # --doc rewrites a stale prose table between its markers and keeps the rest of
            # the page byte for byte; a block indented in a list item stays indented.
            doc = os.path.join(tmp, "paper.md")
            head = "# page\n\nprose before\n\n<!-- table fig16-mu1: begin -->\n"
            middle = "<!-- table fig16-mu1: end -->\n\nprose between\n\n<!-- figures: begin -->\n"
            packing = ("- a bullet:\n\n  <!-- table packing-2.175kg: begin -->\n  | stale |\n"
                       "  <!-- table packing-2.175kg: end -->\n")
            with open(doc, "w") as f:
                f.write(head + "| stale | table |\n" + middle + "old figures\n<!-- figures: end -->\n" +
                        packing + "tail\n")
            subprocess.run([sys.executable, os.path.join(HERE, "..", "scripts", "paper_figures.py"), export,
                            "--doc", doc, "--svg-dir", svg_dir, "--studies", studies], check=True)
            with open(doc) as f:
                drawn = f.read()
            self.assertTrue(drawn.startswith(head + table + "\n" + middle), drawn[:2000])
            self.assertNotIn("stale", drawn)
            packing_lines = "".join(f"  {line}\n" for line in paper_figures.packing_table(by_sweep))
            self.assertTrue(drawn.endswith("<!-- figures: end -->\n- a bullet:\n\n"
                                           "  <!-- table packing-2.175kg: begin -->\n" + packing_lines +
                                           "  <!-- table packing-2.175kg: end -->\ntail\n"), drawn[-1500:])
            self.assertIn("  | poured | not run |", packing_lines)


if __name__ == "__main__":
    if len(sys.argv) > 1:
        BINARY = sys.argv.pop(1)
    unittest.main()
