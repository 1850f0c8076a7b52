#!/usr/bin/env python3
"""The tables and plots of docs/paper.md, drawn from committed exports only.

    scripts/paper_figures.py examples/studies/paper/results/*.jsonl.gz \
        --doc docs/paper.md --svg-dir docs/paper

Reads `granudamp export` files (JSON lines, plain or gzip) holding the sweeps of
examples/studies/paper/ (named `paper-<figure>`), and rewrites the part of docs/paper.md
between the markers `<!-- figures: begin -->` and `<!-- figures: end -->` with one section
per figure: the paper's numbers and ours in one table, the rigid-mass part of the damping
effect, the seed-to-seed scatter, and an SVG plot (docs/paper/<figure>.svg) of our curve
beside the paper's values. A figure whose jobs have not run yet says so, with the number of
jobs still missing; nothing is estimated.

Time-resolved figures (8, 9, 10) come from the stored series (t, z1, z2, floor, ceiling and
wall force, sampled every output.sample_interval_s): over a window of whole drive cycles
ending at each time t, z1, z2 and the forces are fitted by least squares to
a cos(wt) + b sin(wt) + c, the method of the engine's own measurement (docs/model.md "What
is measured"), so the value at the end of the run matches the result's own.

Plain Python 3 standard library, no plotting package.
"""
import argparse
import json
import math
import os
import statistics
import sys

import accuracy_study
from accuracy_study import read_export

# The paper's reported values (docs/model.md "The paper's figures"). Keys are the swept
# value; "T" is the transmissibility (dB), "D" the damping effect (dB).
PAPER = {
    "fig11-frequency": {"axis": "excitation.frequency_Hz", "unit": "Hz",
                        # 170-210 Hz: no value, only the sign the text gives (bare T higher).
                        "points": {170: {"D_text": "> 0"}, 190: {"D_text": "> 0"},
                                   210: {"D_text": "> 0"}, 230: {"T": 15.2, "D": 4.6}},
                        "bare": {230: 19.8},
                        "text": "3 to 5 dB of damping effect in the 210-230 Hz band; the effect "
                                "falls off from 220 Hz; without granules the transmissibility is "
                                "slightly higher than with them at 170-210 Hz (D slightly above 0 "
                                "there: \"The calculated vibration transmittal ratio is slightly "
                                "higher at 170 to 210Hz without granules than that with "
                                "granules\")."},
    "fig12-mass": {"axis": "granules.mass_kg", "unit": "kg",
                   "points": {1.45: {"D": 1.8}, 2.9: {"T": 15.2, "D": 4.6}},
                   "text": "the damping effect grows in proportion to the granule mass. "
                           "(Ours: the poured columns are the same masses on a poured bed, which "
                           "holds at most 2.23 kg of 3 mm lead, so 2.9 kg has none.)",
                   # The same masses on a poured bed (docs/model.md "Packing generators"),
                   # drawn beside the lattice's; the poured bed holds at most 2.23 kg.
                   "poured": "paper-fig12-mass-poured"},
    "fig13-excitation": {"axis": "excitation.acceleration_m_s2", "unit": "m/s^2",
                         "points": {0.5: {"D": 6.9}, 1.0: {"D": 4.6}, 2.0: {"D": 3.1}},
                         "text": "the damping effect improves as the excitation decreases."},
    "fig14-length": {"axis": "link.length_m", "unit": "m",
                     "points": {0.2: {"T": 15.7}, 0.3: {"T": 15.2}, 0.4: {"T": 15.5}},
                     "text": "the transmissibility is almost independent of the length."},
    "fig15-mu2": {"axis": "granules.friction_granule", "unit": "-",
                  "points": {0.3: {"T": 15.2, "D": 4.6}, 0.6: {"T": 14.0, "D": 5.8},
                             0.9: {"T": 14.0, "D": 5.8}},
                  "text": "saturated at 14.0 dB and 5.8 dB from mu2 = 0.6; lower below it "
                          "(the 0.9 point takes the paper's saturated value: 'constant at "
                          "14.0dB and 5.8dB respectively at a friction coefficient of 0.6 "
                          "or over')."},
    "fig16-mu1": {"axis": "granules.friction_wall", "unit": "-",
                  "points": {0.15: {"T": 15.7, "D": 4.1}, 0.3: {"T": 15.2, "D": 4.6},
                             0.6: {"T": 15.2, "D": 4.6}, 0.9: {"T": 15.2, "D": 4.6}},
                  "text": "saturated at 15.2 dB and 4.6 dB from mu1 = 0.3 (the 0.6 and 0.9 "
                          "points take the paper's saturated value: 'constant at 15.2 and 4.6 "
                          "respectively at a friction coefficient of 0.3 or over')."},
}
FIG8_TOTAL_FORCE_N = {0.1: 8.6, 0.2: 10.2, 0.3: 11.5, 0.4: 11.8, 0.5: 12.0}
FIG9_LINK_AMPLITUDE_UM = {0.3: 2.78, 0.4: 2.71, 0.5: 2.69}
FIG10_FINAL_D_DB = {0.75: None, 1.45: 1.8, 2.9: 4.6}
CENTRAL = "paper-00-central"
# The central job's value of each swept axis (examples/scenes/paper-calibrated.json).
PAPER_CENTRAL = {"excitation.frequency_Hz": 230, "granules.mass_kg": 2.9,
                 "excitation.acceleration_m_s2": 1.0, "link.length_m": 0.3,
                 "granules.friction_granule": 0.3, "granules.friction_wall": 0.3}
# The paper's 2.9 kg is the central job's fill ratio 1.0 (docs/model.md "Mass and count").
PAPER_FULL_MASS_KG = 2.9
# g as the engine applies it (engine/world.hpp), for the friction limit mu1 g.
STANDARD_GRAVITY_M_S2 = 9.81


class Job:
    def __init__(self, job, result):
        self.identity = job["identity"]
        self.scene = json.loads(job["scene_json"])
        self.parameters = dict((p, v) for p, v in job["parameters"])
        self.result = json.loads(result["result_json"]) if result else None
        self.series = result.get("series") if result else None
        self.wall_time_s = result["wall_time_s"] if result else None
        self.axes = []

    def value(self, name):
        return self.result.get(name) if self.result else None

    def scene_value(self, path):
        node = self.scene
        for key in path.split("."):
            node = node.get(key) if isinstance(node, dict) else None
        return node

    def columns(self):
        """The stored series as columns t, z1, z2, floor, ceiling, wall."""
        flat = self.series or []
        return [flat[i::6] for i in range(6)]


def load(paths):
    by_sweep = {}
    for path in paths:
        sweeps, jobs, results = read_export(path)
        for p, job in jobs:
            name, axes = sweeps[(p, job["sweep"])]
            j = Job(job, results.get(job["identity"]))
            j.axes = axes  # the paths this sweep varies
            by_sweep.setdefault(name, {})[job["identity"]] = j
    return {name: list(jobs.values()) for name, jobs in by_sweep.items()}


def fit_phasor(t, y, omega):
    """Least-squares a cos(wt) + b sin(wt) + c; returns the phasor a - ib (y = Re(Y e^(iwt)))."""
    n = len(t)
    c = [math.cos(omega * x) for x in t]
    s = [math.sin(omega * x) for x in t]
    rows = [c, s, [1.0] * n]
    A = [[sum(p * q for p, q in zip(rows[i], rows[j])) for j in range(3)] for i in range(3)]
    b = [sum(p * q for p, q in zip(rows[i], y)) for i in range(3)]
    # Gaussian elimination on the 3x3 normal equations (well conditioned over whole cycles).
    for k in range(3):
        pivot = max(range(k, 3), key=lambda i: abs(A[i][k]))
        A[k], A[pivot], b[k], b[pivot] = A[pivot], A[k], b[pivot], b[k]
        for i in range(k + 1, 3):
            f = A[i][k] / A[k][k]
            A[i] = [x - f * y_ for x, y_ in zip(A[i], A[k])]
            b[i] -= f * b[k]
    x = [0.0] * 3
    for i in (2, 1, 0):
        x[i] = (b[i] - sum(A[i][j] * x[j] for j in range(i + 1, 3))) / A[i][i]
    return complex(x[0], -x[1])


def fit_sinusoid(t, y, omega):
    """The amplitude sqrt(a^2 + b^2) of the fit a cos(wt) + b sin(wt) + c."""
    return abs(fit_phasor(t, y, omega))


def last_cycles(job, cycles):
    """The indices of the series samples in the `cycles` drive cycles that end it (the
    window apparent_mass and end_cap_contact read)."""
    t = job.columns()[0]
    return [i for i, x in enumerate(t) if x > t[-1] - cycles / job.scene["excitation"]["frequency_Hz"]]


def apparent_mass(job, cycles=10):
    """How the bed acts on the link over the last `cycles` drive cycles of the series: the
    complex apparent mass m = F / (w^2 Z1), F the force the granules exert on the link (floor +
    ceiling + bore wall, along the axis), Z1 the link's displacement. A bed moving rigidly with
    the link gives m = its mass, real; the part in quadrature (-Im m, positive) is what it
    dissipates: the power the link gives the bed is -(w^3 |Z1|^2 / 2) Im m.
    Returns {"in_phase_kg", "dissipative_kg", "power_W"}, or None without a series."""
    if not job.series:
        return None
    t, z1, _, floor, ceiling, wall = job.columns()
    f = job.scene["excitation"]["frequency_Hz"]
    omega = 2 * math.pi * f
    idx = last_cycles(job, cycles)
    tw = [t[i] for i in idx]
    Z1 = fit_phasor(tw, [z1[i] for i in idx], omega)
    F = fit_phasor(tw, [floor[i] + ceiling[i] + wall[i] for i in idx], omega)
    m = F / (omega * omega * Z1)
    return {"in_phase_kg": m.real, "dissipative_kg": -m.imag,
            "power_W": -0.5 * omega ** 3 * abs(Z1) ** 2 * m.imag}


def link_transmissibility_dB(job, mass_kg):
    """The link's closed form (docs/model.md "Bare link, closed form") carrying a complex
    mass that moves with it: base-excited, m0 z1'' = k (z2 - z1) + c (z2' - z1') + mass w^2 z1,
    T = |k + i c w| / |k + i c w - (m0 + mass) w^2|; two-isolator (eq. (1) as printed),
    T = |k + i c w| / |2 (k + i c w) - (m0 + mass) w^2| (engine/design_curve.hpp
    link_response), in dB. mass = 0 gives the bare link (the result's
    bare_transmissibility_dB), the bed's mass the rigid-mass value
    (rigid_mass_transmissibility_dB); the apparent mass, in phase - i dissipative, the bed as
    it acts (the in-phase part adds to m0, the dissipative part w x it to c). Written here
    again, not called from the engine; the test checks it against the engine's numbers.
    None for the prescribed rig."""
    link = job.scene.get("link", {})
    isolators = {"base-excited": 1, "two-isolator": 2}.get(link.get("model", "base-excited"))
    if isolators is None:
        return None
    omega = 2 * math.pi * job.scene["excitation"]["frequency_Hz"]
    elastic = complex(link["stiffness_N_per_m"], link["damping_Ns_per_m"] * omega)
    return 20 * math.log10(abs(elastic) / abs(isolators * elastic - (link["mass_kg"] + mass_kg) * omega ** 2))


def mass_and_dissipation_dB(job, m):
    """The damping effect the bed's apparent mass m (apparent_mass) gives through the link's
    closed form: its in-phase part alone (as added mass), its dissipative part alone (as a
    damper), and both ("rebuilt", which should give back the measured D). None without a
    series or for another link model."""
    bare = link_transmissibility_dB(job, 0.0)
    if m is None or bare is None:
        return None
    return {"mass": bare - link_transmissibility_dB(job, m["in_phase_kg"]),
            "dissipation": bare - link_transmissibility_dB(job, complex(0, -m["dissipative_kg"])),
            "rebuilt": bare - link_transmissibility_dB(job, complex(m["in_phase_kg"], -m["dissipative_kg"]))}


def split_cell(split):
    """The "D from in-phase mass / dissipation" cell of a mass_and_dissipation_dB split."""
    return f"{fmt(split['mass'])} / {fmt(split['dissipation'])}" if split else "-"


def windowed(job, cycles, times):
    """At each time t: |Z1|, |Z2| and the force amplitudes (floor, ceiling, wall, total) over
    the `cycles` whole drive cycles ending at t. Returns {t: dict}; times whose window starts
    before the excitation or has fewer than 8 samples are left out."""
    t, z1, z2, floor, ceiling, wall = job.columns()
    f = job.scene["excitation"]["frequency_Hz"]
    omega = 2 * math.pi * f
    span = cycles / f
    out = {}
    for end in times:
        idx = [i for i, x in enumerate(t) if end - span < x <= end + 1e-12]
        if len(idx) < 8 or t[idx[0]] < end - span * 1.02 or end - span < 0:
            continue
        tw = [t[i] for i in idx]
        pick = lambda col: [col[i] for i in idx]
        total = [floor[i] + ceiling[i] + wall[i] for i in idx]
        out[end] = {"Z1": fit_sinusoid(tw, pick(z1), omega), "Z2": fit_sinusoid(tw, pick(z2), omega),
                    "floor": fit_sinusoid(tw, pick(floor), omega),
                    "ceiling": fit_sinusoid(tw, pick(ceiling), omega),
                    "wall": fit_sinusoid(tw, pick(wall), omega),
                    "total": fit_sinusoid(tw, total, omega)}
    return out


def end_cap_contact(job, cycles=10):
    """Over the `cycles` drive cycles that end the series: for each end cap (floor,
    ceiling), the share of the samples at which it carries any force, and its mean force
    (N). The paper says the granules touch floor and ceiling only now and then (Fig. 8);
    a bed squeezed between them touches both at every sample."""
    _, _, _, floor, ceiling, _ = job.columns()
    idx = last_cycles(job, cycles)
    return {name: {"in_contact": sum(1 for i in idx if col[i] != 0.0) / len(idx),
                   "mean_N": sum(col[i] for i in idx) / len(idx)}
            for name, col in (("floor", floor), ("ceiling", ceiling))}


def surface_shares(force):
    """Each surface's share of the summed force amplitudes (floor, ceiling, wall) and the sum
    ("summed", N), or None if nothing pushes. The paper's "bottom of the link" is the bore
    wall the bed lies on: its floor and ceiling are the end faces, which it says carry force
    only now and then (docs/model.md "The paper's figures")."""
    summed = force["floor"] + force["ceiling"] + force["wall"]
    if not summed:
        return None
    return dict({k: force[k] / summed for k in ("floor", "ceiling", "wall")}, summed=summed)


def paper_D_cell(point):
    """The paper's D cell: its value, else the sign its text gives ("> 0"), else "-"."""
    if point.get("D") is None and point.get("D_text"):
        return point["D_text"] + " (text)"
    return fmt(point.get("D"), 1)


def fmt(v, digits=2):
    """accuracy_study's cell format, two decimals here (dB to 0.01 is the paper's precision)."""
    return accuracy_study.fmt(v, digits)


# ----------------------------------------------------------------------------- plots

def svg_plot(title, xlabel, ylabel, lines, points, path):
    """Lines: [(label, [(x, y)], colour, dashed)]; points: [(label, [(x, y)], colour)]."""
    W, H, L, R, T, B = 720, 420, 70, 170, 40, 50
    xs = [x for _, pts, *_ in lines + points for x, _ in pts]
    ys = [y for _, pts, *_ in lines + points for _, y in pts]
    if not xs:
        return
    xlo, xhi = min(xs), max(xs)
    ylo, yhi = min(ys + [0.0]), max(ys)
    pad_x = (xhi - xlo) * 0.05 or 1.0
    pad_y = (yhi - ylo) * 0.08 or 1.0
    xlo, xhi, ylo, yhi = xlo - pad_x, xhi + pad_x, ylo - pad_y, yhi + pad_y
    X = lambda v: L + (v - xlo) / (xhi - xlo) * (W - L - R)
    Y = lambda v: T + (1 - (v - ylo) / (yhi - ylo)) * (H - T - B)
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
         f'font-family="sans-serif" font-size="11">',
         f'<text x="{(L + W - R) / 2}" y="20" text-anchor="middle" font-size="13">{title}</text>',
         f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="#444"/>']
    for lo, hi, horizontal in ((xlo, xhi, True), (ylo, yhi, False)):
        step = 10 ** math.floor(math.log10((hi - lo) / 4))
        for m in (1, 2, 5, 10):
            if (hi - lo) / (m * step) <= 7:
                step *= m
                break
        v = math.ceil(lo / step) * step
        while v <= hi:
            if horizontal:
                s.append(f'<line x1="{X(v):.1f}" y1="{H - B}" x2="{X(v):.1f}" y2="{H - B + 4}" stroke="#444"/>')
                s.append(f'<text x="{X(v):.1f}" y="{H - B + 16}" text-anchor="middle">{v:g}</text>')
            else:
                s.append(f'<line x1="{L - 4}" y1="{Y(v):.1f}" x2="{L}" y2="{Y(v):.1f}" stroke="#444"/>')
                s.append(f'<text x="{L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end">{v:g}</text>')
            v += step
    s.append(f'<text x="{(L + W - R) / 2}" y="{H - 12}" text-anchor="middle">{xlabel}</text>')
    s.append(f'<text x="16" y="{(T + H - B) / 2}" text-anchor="middle" '
             f'transform="rotate(-90 16 {(T + H - B) / 2})">{ylabel}</text>')
    legend_y = T + 10
    for label, pts, colour, dashed in lines:
        pts = sorted(pts)
        dash = ' stroke-dasharray="6,4"' if dashed else ""
        s.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.8"{dash} points="' +
                 " ".join(f"{X(x):.1f},{Y(y):.1f}" for x, y in pts) + '"/>')
        s.append(f'<line x1="{W - R + 10}" y1="{legend_y}" x2="{W - R + 30}" y2="{legend_y}" '
                 f'stroke="{colour}" stroke-width="1.8"{dash}/>')
        s.append(f'<text x="{W - R + 34}" y="{legend_y + 4}">{label}</text>')
        legend_y += 16
    for label, pts, colour in points:
        # Squares, so that the paper's values differ from our lines by shape, not only colour.
        for x, y in pts:
            s.append(f'<rect x="{X(x) - 4:.1f}" y="{Y(y) - 4:.1f}" width="8" height="8" '
                     f'fill="none" stroke="{colour}" stroke-width="1.8"/>')
        s.append(f'<rect x="{W - R + 16}" y="{legend_y - 4}" width="8" height="8" fill="none" '
                 f'stroke="{colour}" stroke-width="1.8"/>')
        s.append(f'<text x="{W - R + 34}" y="{legend_y + 4}">{label}</text>')
        legend_y += 16
    s.append("</svg>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(s) + "\n")


# ----------------------------------------------------------------------------- tables

def table_row(cells):
    """A markdown table row; an empty cell is written "| |"."""
    return "|" + "|".join(f" {c} " if c else " " for c in cells) + "|"


def scatter_of(by_sweep):
    """(sample standard deviation of the damping effect, packings, the bed in words) over the
    paper-scatter sweep's finished jobs; (None, n, bed) below two."""
    done = [j for j in by_sweep.get("paper-scatter", []) if j.result]
    effects = [j.value("damping_effect_dB") for j in done]
    bed = (f"{fmt(done[0].value('granule_mass_kg'))} kg "
           f"{done[0].scene['granules'].get('packing', 'lattice')}" if done else "")
    return (statistics.stdev(effects) if len(effects) > 1 else None, len(effects), bed)


def planned_values(studies_dir, name, axis):
    """The values of `axis` that the figure's sweep file asks for (examples/studies/paper/)."""
    path = os.path.join(studies_dir, name + ".json")
    if not os.path.exists(path):
        return []
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    return [v for a in doc.get("axes", []) if a["path"] == axis for v in a["values"]]


def figure_rows(name, by_sweep, studies_dir):
    """The jobs of a swept figure by the swept value: its sweep's jobs and the central job
    (the centre of every figure), the values its sweep file asks for that have no result
    yet as None; a value with a finished job keeps that one."""
    axis = PAPER[name]["axis"]
    jobs = list(by_sweep.get("paper-" + name, []))
    central = [j for j in by_sweep.get(CENTRAL, []) if j.result]
    rows = {}
    for j in jobs + central:
        key = j.parameters.get(axis, j.scene_value(axis))
        if key is None and axis == "granules.mass_kg":
            key = PAPER_FULL_MASS_KG  # the central job: fill ratio 1.0 read as 2.9 kg
        if key is not None and (key not in rows or (j.result and not rows[key].result)):
            rows[key] = j
    planned = set(planned_values(studies_dir, name, axis)) | {PAPER_CENTRAL[axis]}
    for key in planned - set(rows):
        rows[key] = None
    return rows


def second_bed_rows(name, by_sweep, studies_dir):
    """The jobs of a figure's second bed (PAPER[name]["poured"]) by the swept value, the
    values its sweep file asks for without a job as None; {} for a figure without one."""
    sweep = PAPER[name].get("poured")
    if not sweep:
        return {}
    axis = PAPER[name]["axis"]
    rows = {k: None for k in planned_values(studies_dir, sweep[len("paper-"):], axis)}
    rows.update((j.parameters.get(axis), j) for j in by_sweep.get(sweep, []))
    return rows


def swept_figure(name, by_sweep, svg_dir, scatter, studies_dir):
    spec = PAPER[name]
    axis = spec["axis"]
    lines = []
    rows = figure_rows(name, by_sweep, studies_dir)
    # A second bed (spec["poured"]): a row for each of its values too.
    poured = second_bed_rows(name, by_sweep, studies_dir)
    for key in poured:
        rows.setdefault(key, None)
    missing = sum(1 for j in rows.values() if not (j and j.result))
    missing_poured = sum(1 for j in poured.values() if not (j and j.result))
    header = [f"{axis} ({spec['unit']})", "T ours (dB)", "T paper (dB)", "D ours (dB)", "D paper (dB)",
              "D rigid mass (dB)", "D dissipative (dB)"]
    header += ["D poured (dB)", "D dissipative poured (dB)"] if poured else []
    header += ["granules (kg)", "steady state"]
    lines.append(table_row(header))
    lines.append("|" + "---|" * len(header))
    ours_T, ours_D, rigid_D, paper_T, paper_D, bare, poured_D = [], [], [], [], [], [], []
    for key in sorted(rows):
        j = rows[key]
        p = spec["points"].get(key, {})
        if p.get("T") is not None:
            paper_T.append((key, p["T"]))
        if p.get("D") is not None:
            paper_D.append((key, p["D"]))
        poured_cells = []
        if poured:
            q = poured.get(key, "absent")
            if q == "absent":
                poured_cells = ["-", ""]  # no poured job asked for (2.9 kg does not fit)
            elif not (q and q.result):
                poured_cells = ["not run", ""]
            else:
                poured_D.append((key, q.value("damping_effect_dB")))
                poured_cells = [fmt(q.value("damping_effect_dB")),
                                fmt(q.value("dissipative_damping_effect_dB"))]
        if not (j and j.result):
            cells = [f"{key:g}", "not run", fmt(p.get("T"), 1), "not run", paper_D_cell(p), "", ""]
            lines.append(table_row(cells + poured_cells + ["", ""]))
            continue
        T, D = j.value("transmissibility_dB"), j.value("damping_effect_dB")
        ours_T.append((key, T))
        ours_D.append((key, D))
        rigid_D.append((key, j.value("rigid_mass_damping_effect_dB")))
        bare.append((key, j.value("bare_transmissibility_dB")))
        cells = [f"{key:g}", fmt(T), fmt(p.get("T"), 1), fmt(D), paper_D_cell(p),
                 fmt(j.value("rigid_mass_damping_effect_dB")), fmt(j.value("dissipative_damping_effect_dB"))]
        tail = [fmt(j.value("granule_mass_kg")), fmt(j.result["steady_state"]["reached"])]
        lines.append(table_row(cells + poured_cells + tail))
    lines.append("")
    lines.append(f"The paper: {spec['text']}")
    if scatter[0] is not None:
        lines.append(f"Seed-to-seed scatter of the damping effect (sweep paper-scatter: {scatter[2]}, "
                     f"{scatter[1]} packings): {scatter[0]:.3f} dB; a lattice bed does not depend "
                     f"on the seed.")
    if missing:
        lines.append(f"**{missing} of {len(rows)} jobs not run yet** (`scripts/paper_study.sh {name}`).")
    if missing_poured:
        lines.append(f"**{missing_poured} of {len(poured)} poured jobs not run yet** "
                     f"(`scripts/paper_study.sh {spec['poured'][len('paper-'):]}`).")
    if ours_D or ours_T:
        path = f"{svg_dir}/{name}.svg"
        plot_lines = []
        if name == "fig11-frequency" or name == "fig14-length":
            plot_lines = [("T with granules", ours_T, "#36c", False),
                          ("T bare (closed form)", bare, "#444", True)]
            plot_points = [("paper T", paper_T, "#c33")]
            ylabel = "transmissibility T (dB)"
        else:
            plot_lines = [("D (DEM)", ours_D, "#36c", False), ("D rigid mass", rigid_D, "#888", True)]
            if poured_D:
                plot_lines.insert(1, ("D poured (DEM)", poured_D, "#393", False))
            plot_points = [("paper D", paper_D, "#c33")]
            ylabel = "damping effect D (dB)"
        svg_plot(f"Paper {name.split('-')[0].replace('fig', 'Fig. ')}: ours and the paper's",
                 f"{axis} ({spec['unit']})", ylabel, plot_lines, plot_points, path)
        lines.append(f"![{name}](paper/{name}.svg)")
    return lines


def mechanism_table(name, by_sweep, studies_dir):
    """The table of a figure's prose section in docs/paper.md ("what agrees, what does not"):
    for each swept value, the paper's numbers and ours beside what says how the bed acts on
    the link: the link's acceleration against the friction limit mu1 g, the bed's apparent
    mass (in phase, dissipative) and the power into it, the axial force amplitudes from the
    bore wall and the end caps (floor + ceiling), the energy the run's contacts dissipated,
    and the job's wall time. Drawn from the export like every other table, so that the
    numbers the prose reads cannot go stale. Values without a finished job say "not run"."""
    # A second bed's sweep (PAPER[...]["poured"]) has a table of its own, its figure's spec.
    figure = next((f for f in PAPER if PAPER[f].get("poured") == "paper-" + name), name)
    spec = PAPER[figure]
    rows = (figure_rows(name, by_sweep, studies_dir) if figure == name
            else second_bed_rows(figure, by_sweep, studies_dir))
    header = [f"{spec['axis'].split('.')[-1]} ({spec['unit']})", "granules", "bed (kg)", "T ours (dB)",
              "T paper (dB)", "D ours (dB)", "D paper (dB)", "D rigid mass (dB)",
              "link acceleration (m/s^2)", "link acceleration / mu1 g", "in phase / bed",
              "dissipative (kg)", "power into the bed (mW)", "D from in-phase mass / dissipation (dB)",
              "axial force, bore wall / end caps (N)",
              "energy into friction / normal damping (mJ)", "wall time (s)"]
    # The bare link's transmissibility (closed form) gets a column where it differs from
    # row to row (the frequency of Fig. 11); elsewhere it is one number, said in the note.
    bares = {round(j.value("bare_transmissibility_dB"), 2) for j in rows.values() if j and j.result}
    with_bare = len(bares) > 1
    if with_bare:
        header.insert(header.index("T paper (dB)") + 1, "T bare (dB)")
    lines = [table_row(header), "|" + "---|" * len(header)]
    # The threads each job ran on: said once in the note when all share them, else per cell.
    threads = {j.value("threads") for j in rows.values() if j and j.result}
    for key, j in sorted(rows.items()):
        p = spec["points"].get(key, {})
        if not (j and j.result):
            paper = {"T paper (dB)": fmt(p.get("T"), 1), "D paper (dB)": paper_D_cell(p)}
            lines.append(table_row([f"{key:g}", "not run"] + [paper.get(h, "") for h in header[2:]]))
            continue
        bed_kg = j.value("granule_mass_kg")
        omega = 2 * math.pi * j.scene["excitation"]["frequency_Hz"]
        accel = omega ** 2 * j.value("link_amplitude_m")
        mu1_g = j.scene["granules"]["friction_wall"] * STANDARD_GRAVITY_M_S2
        m = apparent_mass(j)
        split = mass_and_dissipation_dB(j, m)
        force = j.value("contact_force_amplitude_N") or {}
        energy = j.value("energy") or {}
        joules = [energy.get("dissipated_friction_J"), energy.get("dissipated_normal_J")]
        lines.append(table_row([
            f"{key:g}", f"{j.value('granule_count'):,}", fmt(bed_kg),
            fmt(j.value("transmissibility_dB")), fmt(p.get("T"), 1)] +
            [fmt(j.value("bare_transmissibility_dB"))] * with_bare + [
            fmt(j.value("damping_effect_dB")), paper_D_cell(p),
            fmt(j.value("rigid_mass_damping_effect_dB")), fmt(accel),
            fmt(accel / mu1_g, 1) if mu1_g > 0 else "-",
            fmt(m["in_phase_kg"] / bed_kg) if m else "-", fmt(m["dissipative_kg"]) if m else "-",
            fmt(m["power_W"] * 1e3, 1) if m else "-",
            split_cell(split),
            f"{fmt(force.get('wall'))} / {fmt(force.get('floor'))} + {fmt(force.get('ceiling'))}",
            " / ".join(fmt(x * 1e3 if x is not None else None) for x in joules),
            (f"{j.wall_time_s:,.0f}" if j.wall_time_s is not None else "-") +
            (f" ({threads_phrase(j.value('threads'))})" if len(threads) > 1 else "")]))
    on = on_threads(threads)
    lines += ["", "(Drawn by `scripts/paper_figures.py` from the export. Force amplitudes at the drive "
              "frequency over the last 10 cycles, floor + ceiling for the end caps; energies over "
              "the shaking: sliding friction with tangential damping, and normal damping, which "
              "is where impacts lose their energy; D from in-phase mass / dissipation: the bare link's "
              "closed form less the same link carrying the in-phase part of the bed's apparent "
              "mass alone, or its dissipative part alone as a damper; "
              f"mu1 g with g = {STANDARD_GRAVITY_M_S2:g} m/s^2; wall time{on}, "
              "settling (or the wait for a shared settle) included; a bed taken from the store costs none.)"]
    return lines


def on_threads(threads):
    """' on N threads' for a table's note when every job in it ran on the same N threads
    (the set `threads`), '' when they differ (mechanism_table then says it per cell)."""
    if len(threads) != 1:
        return ""
    [n] = threads
    return f" on {threads_phrase(n)}"


def threads_phrase(n):
    """'1 thread', '2 threads'."""
    return f"{n} thread{'' if n == 1 else 's'}"


def cost_table(by_sweep):
    """What the study's finished jobs cost, measured (docs/paper.md "What it costs"): for each
    paper sweep in the export's order (the order they were first run), its jobs, those
    finished, those first run in it (a job shared by sweeps, the central job above all, is
    counted in the first that holds it), their particle-steps (granules x steps, settling
    included), wall time and rate. Beside the plan's upper bounds, which the page gives by
    hand from `granudamp plan`; nothing here is predicted."""
    header = ["sweep", "jobs", "finished", "of them first run here", "particle-steps",
              "wall time (h)", "core-hours", "particle-steps/s (median)"]
    lines = [table_row(header), "|" + "---|" * len(header)]
    seen, every, threads = set(), {}, set()
    for name, jobs in by_sweep.items():
        if not name.startswith("paper-") or name.startswith("paper-acc-"):
            continue
        done = [j for j in jobs if j.result]
        new = [j for j in done if j.identity not in seen]
        seen |= {j.identity for j in done}
        every.update((j.identity, j) for j in jobs if j.result or j.identity not in every)
        threads |= {j.value("threads") for j in new}
        lines.append(table_row(cost_cells(name[len("paper-"):], jobs, done, new)))
    done = [j for j in every.values() if j.result]
    lines.append(table_row(cost_cells("all", list(every.values()), done, done)))
    on = on_threads(threads)
    lines += ["", f"(Drawn by `scripts/paper_figures.py` from the export: the finished jobs' own step "
              f"counts and wall times{on}, summed over the jobs (jobs that ran side by side "
              f"overlap in time); core-hours are each job's wall time times its threads; "
              f"\"all\" counts each job once.)"]
    return lines


def cost_cells(label, jobs, done, new):
    """One row of cost_table: the jobs' counts, and what those first run here took."""
    steps = sum(j.value("granule_count") * j.value("steps") for j in new)
    rates = [j.value("particle_steps_per_s") for j in new]
    return [label, f"{len(jobs)}", f"{len(done)}", f"{len(new)}", f"{steps:.2e}" if new else "-",
            fmt(sum(j.wall_time_s for j in new) / 3600) if new else "-",
            fmt(sum(j.wall_time_s * j.value("threads") for j in new) / 3600) if new else "-",
            f"{statistics.median(rates):.2e}" if rates else "-"]


def d_over_time(job, times):
    """The damping effect at each time of `times` from the series: the bare
    transmissibility minus 20 log10(|Z1| / |Z2|) over the 10 drive cycles ending there (as
    Fig. 10 draws it); None where the window does not fit."""
    w = windowed(job, 10, times)
    bare = job.value("bare_transmissibility_dB")
    return [bare - 20 * math.log10(w[t]["Z1"] / w[t]["Z2"]) if t in w else None for t in times]


# What the pressed runs support, by (count, preload N); filled in from their results.
PRESSED_STATUS = {
    (17000, 0.0): "supported for D, not for the force: the denser bed (solid fraction 0.638 "
                  "against 0.628) dissipates about twice as much and raises D by 1.35 dB; the "
                  "force rises 11 % and stays at 58 % of the paper's",
    (16750, 100.0): "the preload does not last (bolted at 100 N, the bed at rest keeps 2.1 N on "
                    "the cap); what the press leaves is compaction (0.643), which raises D by "
                    "1.56 dB and the force by 15 %",
}

# The candidate causes of the gap between our damping effect and the paper's
# (docs/paper.md "Why our damping is smaller: the verdict so far"). Each names the run
# that tests it, as (variant sweep, baseline sweep, baseline swept value) or None where
# no run exists yet, and what the paper's text says for it.
VERDICT = [
    ("the link: eq. (1) as printed, two isolators of k/2 and c/2",
     ("paper-link-two-isolator-0p75kg", "paper-fig12-mass", 0.75),
     "eq. (1): k (z2 - 2 z1) + c (z2' - 2 z1'); Table 1's k is m0 (2 pi 230 Hz)^2, their sum",
     "supported for D (doubles it), not for the force"),
    ("the link, central bed at 0.5 s", ("paper-link-two-isolator-central", CENTRAL, None),
     "as above", "explains D (5.35 against the paper's 4.6, 0.75 dB over where our default is "
     "1.9 dB under); the force stays at 42 % of the paper's"),
    ("the link, Fig. 12's 1.45 kg: the mass step", ("paper-link-two-isolator-fig12", "paper-fig12-mass", 1.45),
     "Fig. 12: \"The damping effect was 4.6dB at a granule filling ratio of 100% (mass of "
     "granules: 2.9kg) and 1.8dB at a ratio of 50% (mass of granules: 1.45kg)\"",
     "supported for the step, not for the level: from 1.45 kg to the central bed D rises by "
     "+2.85 dB (2.50 to 5.35), the paper's +2.8, where our default link gives +1.42 (1.30 to "
     "2.72); at 1.45 kg D is 0.7 dB over the paper's 1.8, as at the central bed it is 0.75 dB "
     "over"),
    ("Table 1's 0.04 as the damping constant alpha, not e",
     ("paper-restitution-alpha-0p75kg", "paper-fig12-mass", 0.75),
     "Table 1: \"Restitution coefficient 0.04\"; eq. (9)'s \"alpha is a dimensionless constant "
     "used as the restitution coefficient\"", "refuted at 230 Hz on this bed"),
    ("Table 1's 0.04 as alpha, the central bed either side of 230 Hz",
     ("at-time", "paper-restitution-alpha-central", "paper-fig11-frequency", "excitation.frequency_Hz", 0.3),
     "as above", "refuted: it moves D by +0.30 dB at 210 Hz and -0.36 dB at 250 Hz (less of the bed "
     "moves in phase, 0.52 against 0.70 kg at 210 Hz, which shifts the band a little down), D at "
     "210 Hz stays below zero where the paper's is above, and the force falls by 10-17 %"),
    ("the wall's friction limits the bed (mu1 0.3 -> 0.9)",
     ("paper-fig16-mu1", "paper-fig16-mu1", 0.3), "Fig. 16: D grows with mu1", "refuted as the limit"),
    ("the paper's count: 18,000 granules, denser than our lattice", None,
     "Table 1: \"Number 18,000 (Max.)\"; the figures: 2.9 kg",
     "cannot be built: the press (docs/model.md \"A pressed bed\") refuses it where a granule "
     "overlap passes 1 % of the diameter, 14.3 mm short of home at 0.1 m/s (17.6 mm at 0.5 m/s), "
     "about 17,200 granules in the rod at that limit"),
    ("a denser bed: 17,000 granules pressed home", ("pressed", 17000, 0.0),
     "as above, the most the press builds", PRESSED_STATUS.get((17000, 0.0), "open: running")),
    ("the bed pre-stressed: the lattice's 16,750 pressed on to 100 N", ("pressed", 16750, 100.0),
     "not stated", PRESSED_STATUS.get((16750, 100.0), "open: running")),
    ("the force's \"amplitude\" read as its peak-to-peak swing", ("peak-to-peak",),
     "Fig. 8: \"The amplitude of the total contact force fP ... 12.0N at 0.5s\"; Fig. 9, of "
     "the forced displacement: \"1.0m/s2, amplitude: 0.469 µm\"",
     "not supported by the text: the peak-to-peak swing matches the paper's 12.0 N at 0.5 s "
     "under our default link (and is 17 % under it with eq. (1) as printed), but the paper uses "
     "\"amplitude\" for the single amplitude (0.469 um is 0.98 m/s^2 / (2 pi 230 Hz)^2), reads T "
     "from the single amplitudes of Z1 and Z2, and its force grows by 40 % from 0.1 to 0.5 s "
     "where ours grows by 2-7 % read either way (the force-reading table)"),
]


def verdict_table(by_sweep):
    """One row per candidate cause (VERDICT): the run that tests it, its D and force against
    its baseline's, and the status the runs support."""
    def job_of(sweep, value=None, axis=None):
        for j in by_sweep.get(sweep, []):
            if not j.result:
                continue
            if value is None or axis is None or abs((j.parameters.get(axis) or 0) - value) < 1e-9:
                return j
        return None
    rows = ["| candidate cause | the paper's text | run (sweep) | D: run / baseline (dB) | "
            "force: run / baseline (N) | status |", "|---|---|---|---|---|---|"]
    for cause, run, text, status in VERDICT:
        if run is None:
            rows.append(f"| {cause} | {text} | - | - | - | {status} |")
            continue
        if run[0] == "at-time":  # each job of a variant sweep against its twin, both at t_s
            _, variant, baseline, axis, t_s = run
            pairs = []
            for v in sorted((j for j in by_sweep.get(variant, []) if j.result and j.series),
                            key=lambda j: j.parameters.get(axis) or 0):
                b = next((j for j in by_sweep.get(baseline, []) if j.result and j.series and
                          abs((j.parameters.get(axis) or 0) - (v.parameters.get(axis) or 0)) < 1e-9), None)
                wv, wb = at_time(v, t_s), at_time(b, t_s) if b else None
                if wv and wb:
                    pairs.append((v.parameters.get(axis), wv, wb))
            if not pairs:
                rows.append(f"| {cause} | {text} | `{variant}`: not run | - | - | {status} |")
                continue
            unit = {"excitation.frequency_Hz": " Hz"}.get(axis, "")
            at = "; ".join(f"{x:g}{unit}" for x, _, _ in pairs)
            d = "; ".join(f"{fmt(wv['D'])} / {fmt(wb['D'])}" for _, wv, wb in pairs)
            force = "; ".join(f"{fmt(wv['total_N'], 1)} / {fmt(wb['total_N'], 1)}" for _, wv, wb in pairs)
            rows.append(f"| {cause} | {text} | `{variant}` ({at}, at {t_s:g} s, against `{baseline}` "
                        f"then) | {d} | {force} | {status} |")
            continue
        if run[0] == "peak-to-peak":  # the central job's series at 0.5 s read two ways
            found = [(label, sweep, cells) for label, sweep, cells in force_reading_rows(by_sweep)[:2]
                     if cells and 0.5 in cells]
            if not found:
                rows.append(f"| {cause} | {text} | `{CENTRAL}`: not run | - | - | {status} |")
                continue
            runs = "; ".join(f"`{sweep}`" for _, sweep, _ in found)
            force = "; ".join(f"{fmt(cells[0.5][1], 1)} / {fmt(cells[0.5][0], 1)}" for _, _, cells in found)
            rows.append(f"| {cause} | {text} | {runs} (their series at 0.5 s; peak-to-peak against "
                        f"amplitude) | unchanged | {force} | {status} |")
            continue
        if run[0] == "pressed":  # at PRESSED_AT_S, against the central job's series then
            found = {(j.value("granule_count"), j.parameters.get("granules.end_cap_preload_N") or 0.0): w
                     for _, j, w in pressed_rows(by_sweep)[1:] if w is not None}
            central = pressed_rows(by_sweep)[:1]
            v, b = found.get(run[1:]), central[0][2] if central else None
            if v is None or b is None:
                rows.append(f"| {cause} | {text} | `{PRESSED}`: not run | - | - | {status} |")
                continue
            rows.append(f"| {cause} | {text} | `{PRESSED}` ({run[1]:,} granules, at 0.3 s) | "
                        f"{fmt(v['D'])} / {fmt(b['D'])} | {fmt(v['total_N'], 1)} / "
                        f"{fmt(b['total_N'], 1)} | {status} |")
            continue
        variant, baseline, value = run
        if variant == baseline:  # a swept figure: its top value against its baseline value
            jobs = sorted((j for j in by_sweep.get(variant, []) if j.result),
                          key=lambda j: j.parameters.get("granules.friction_wall", 0))
            v = jobs[-1] if jobs else None
            b = job_of(baseline, value, "granules.friction_wall")
        else:
            # The variant's job of the same mass where the variant sweeps the mass too.
            v = (job_of(variant, value, "granules.mass_kg") if value is not None else None) or job_of(variant)
            b = job_of(baseline, value, "granules.mass_kg") if value is not None else job_of(baseline)
        if v is None or b is None:
            rows.append(f"| {cause} | {text} | `{variant}`: not run | - | - | {status} |")
            continue
        d = f"{fmt(v.value('damping_effect_dB'))} / {fmt(b.value('damping_effect_dB'))}"
        force = (f"{fmt(v.value('contact_force_amplitude_N')['total'], 1)} / "
                 f"{fmt(b.value('contact_force_amplitude_N')['total'], 1)}")
        rows.append(f"| {cause} | {text} | `{variant}` ({v.value('granule_count'):,} granules) | "
                    f"{d} | {force} | {status} |")
    return rows


# Issue 35's pressed beds (docs/model.md "A pressed bed"), run for 0.3 s of excitation and
# set beside the central job's series at the same time.
PRESSED = "paper-pressed-central"
PRESSED_AT_S = 0.3


def at_time(job, t_s, cycles=10):
    """A job's figures over the `cycles` drive cycles ending at t_s of its series: D as
    Fig. 10 draws it (d_over_time), |Z1| (m), the amplitude of the granules' total force on
    the link (floor + ceiling + bore wall, N, as the result's contact_force_amplitude_N
    total), the bore wall's share of the three surfaces' amplitudes, and the apparent mass
    over that window. None where the window does not fit."""
    w = windowed(job, cycles, [t_s]).get(t_s)
    if w is None:
        return None
    d = d_over_time(job, [t_s])[0]
    surfaces = abs(w["floor"]) + abs(w["ceiling"]) + abs(w["wall"])
    t, z1, _, floor, ceiling, wall = job.columns()
    omega = 2 * math.pi * job.scene["excitation"]["frequency_Hz"]
    idx = [i for i, x in enumerate(t) if t_s - cycles / job.scene["excitation"]["frequency_Hz"] < x <= t_s + 1e-12]
    tw = [t[i] for i in idx]
    Z1 = fit_phasor(tw, [z1[i] for i in idx], omega)
    F = fit_phasor(tw, [floor[i] + ceiling[i] + wall[i] for i in idx], omega)
    m = F / (omega * omega * Z1)
    return {"D": d, "Z1": abs(w["Z1"]), "total_N": abs(w["total"]),
            "wall_share": abs(w["wall"]) / surfaces,
            "in_phase_kg": m.real, "dissipative_kg": -m.imag}


def peak_to_peak_N(job, t_s, cycles=10):
    """The peak-to-peak swing of the granules' total force on the link (floor + ceiling +
    bore wall, N) in each of the `cycles` drive cycles ending at t_s of the series, their
    median: the height of the trace one would read off a time history such as the paper's
    Fig. 8. None where the window does not fit."""
    t, _, _, floor, ceiling, wall = job.columns()
    f = job.scene["excitation"]["frequency_Hz"]
    if not t or t_s - cycles / f < t[0] or t_s > t[-1] + 1e-12:
        return None
    swings = []
    for c in range(cycles):
        lo, hi = t_s - (c + 1) / f, t_s - c / f
        v = [floor[i] + ceiling[i] + wall[i] for i, x in enumerate(t) if lo < x <= hi + 1e-12]
        if v:
            swings.append(max(v) - min(v))
    return statistics.median(swings) if swings else None


# The jobs at the central point whose series the force-reading table reads: (label, sweep,
# the parameters that pick the job out of its sweep, or None for its only job).
FORCE_READING_JOBS = [
    ("lattice, our default link", "paper-00-central", None),
    ("lattice, eq. (1) as printed (two isolators)", "paper-link-two-isolator-central", None),
    ("17,000 granules pressed home, our default link", "paper-pressed-central",
     {"granules.count": 17000}),
    ("16,750 pressed on to 100 N, our default link", "paper-pressed-central",
     {"granules.count": 16750}),
]


def force_reading_rows(by_sweep):
    """Each central-point job of FORCE_READING_JOBS at every time of Fig. 8 its series
    reaches: (label, sweep, {t_s: (fundamental amplitude N, peak-to-peak N)})."""
    rows = []
    for label, sweep, pick in FORCE_READING_JOBS:
        job = next((j for j in by_sweep.get(sweep, []) if j.result and j.series and
                    all(abs((j.parameters.get(k) or 0) - v) < 1e-9 for k, v in (pick or {}).items())), None)
        if job is None:
            rows.append((label, sweep, None))
            continue
        cells = {}
        for t_s in FIG8_TOTAL_FORCE_N:
            w = windowed(job, 10, [t_s]).get(t_s)
            pp = peak_to_peak_N(job, t_s)
            if w is not None and pp is not None:
                cells[t_s] = (abs(w["total"]), pp)
        rows.append((label, sweep, cells))
    return rows


def force_reading_table(by_sweep):
    """The total force of the central-point jobs read two ways beside Fig. 8's values: the
    amplitude of its fundamental (what the result reports) and its peak-to-peak swing."""
    times = list(FIG8_TOTAL_FORCE_N)
    rows = [table_row(["job (sweep)"] + [f"{t:g} s: amplitude / peak-to-peak (N)" for t in times]),
            "|" + "---|" * (len(times) + 1),
            table_row(["the paper's Fig. 8, \"the amplitude of the total contact force\""] +
                      [fmt(FIG8_TOTAL_FORCE_N[t], 1) for t in times])]
    for label, sweep, cells in force_reading_rows(by_sweep):
        if cells is None:
            rows.append(table_row([f"{label} (`{sweep}`): not run"] + ["-"] * len(times)))
            continue
        rows.append(table_row([f"{label} (`{sweep}`)"] +
                              [f"{fmt(cells[t][0], 1)} / {fmt(cells[t][1], 1)}" if t in cells else "-"
                               for t in times]))
    return rows


def pressed_rows(by_sweep):
    """The central bed and the pressed beds, each at PRESSED_AT_S: what the bed is (from its
    settle report) and what it does to the link."""
    out = []
    central = next((j for j in by_sweep.get(CENTRAL, []) if j.result), None)
    if central is not None:
        out.append(("lattice, as the figures (`paper-00-central`)", central, at_time(central, PRESSED_AT_S)))
    for j in sorted((j for j in by_sweep.get(PRESSED, []) if j.result),
                    key=lambda j: (j.value("granule_count"), j.parameters.get("granules.end_cap_preload_N") or 0)):
        preload = j.parameters.get("granules.end_cap_preload_N") or 0
        what = f"pressed, {j.value('granule_count'):,} granules" + (
            f", preload {preload:g} N" if preload else ", home without preload")
        out.append((what + f" (`{PRESSED}`)", j, at_time(j, PRESSED_AT_S)))
    return out


def pressed_table(by_sweep):
    rows = ["| bed | granules (kg) | solid fraction | coordination | end cap force: floor / ceiling (N) "
            "| largest overlap (% of d) | D at 0.3 s (dB) | |Z1| (um) | force amplitude (N), the bore wall's share "
            "| apparent mass: in phase / dissipative (kg) |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    for what, j, w in pressed_rows(by_sweep):
        st = j.value("settle") or {}
        caps = st.get("end_cap_force_N")
        cap_text = f"{fmt(caps['floor'], 1)} / {fmt(caps['ceiling'], 1)}" if caps else "-"
        frac = lambda k, d=3: fmt(st[k], d) if k in st else "-"
        if "solid_fraction" not in st:  # a bed settled before it was reported: by count
            r_m = 0.5 * j.scene["granules"]["diameter_m"]
            bore_m3 = math.pi * (0.5 * j.scene["link"]["inner_diameter_m"]) ** 2 * j.scene["link"]["length_m"]
            st = dict(st, solid_fraction=j.value("granule_count") * 4 / 3 * math.pi * r_m ** 3 / bore_m3)
        overlap = fmt(100 * st["largest_overlap_fraction"], 3) if "largest_overlap_fraction" in st else "-"
        if w is None:
            rows.append(f"| {what} | {j.value('granule_count'):,} | {frac('solid_fraction')} | "
                        f"{frac('coordination_number', 2)} | {cap_text} | {overlap} | - | - | - | - |")
            continue
        rows.append(
            f"| {what} | {j.value('granule_count'):,} ({fmt(j.value('granule_mass_kg'))}) | "
            f"{frac('solid_fraction')} | {frac('coordination_number', 2)} | {cap_text} | {overlap} | "
            f"{fmt(w['D'])} | {fmt(1e6 * w['Z1'])} | {fmt(w['total_N'], 1)}, "
            f"{fmt(100 * w['wall_share'], 0)} % | "
            f"{fmt(w['in_phase_kg'], 3)} / {fmt(w['dissipative_kg'], 3)} |")
    return rows


# Pairs of runs of one bed under two links (docs/paper.md "Why our damping is smaller: the
# verdict so far", docs/design-curves.md "Checked against coupled runs"): the variant's
# sweep, the baseline's sweep with its swept mass (None: the sweep's one job), and the
# sweeps that ran the same bed at other base accelerations (its apparent mass at other
# link amplitudes).
LINK_PREDICTIONS = [
    ("paper-link-two-isolator-0p75kg", "paper-fig12-mass", 0.75, []),
    ("paper-link-two-isolator-central", CENTRAL, None, ["paper-fig13-excitation"]),
]


def predicted_under(baseline, variant):
    """The damping effect the baseline job's bed would give under the variant job's link: the
    baseline's apparent mass (apparent_mass, from its own coupled run) put through the
    variant's link closed form (link_transmissibility_dB) at the variant's excitation, with
    the mass as measured at the baseline's link amplitude."""
    m = apparent_mass(baseline)
    if m is None:
        return None
    bare = link_transmissibility_dB(variant, 0.0)
    return bare - link_transmissibility_dB(variant, complex(m["in_phase_kg"], -m["dissipative_kg"]))


def predicted_from_map(points, variant):
    """The design-curve fast path (engine/design_curve.hpp predict_link) on a map of one
    frequency built from coupled runs of the bed: points are (link amplitude m, apparent
    mass) pairs; M(A) is linear in ln A between them (constant beyond; one point: constant),
    and the variant's link amplitude A solves A = |Z1/Z2|(M(A)) |Z2|, scanned on a log grid
    over the map's range and refined by bisection. Returns (D, A) of the first branch, or
    None where the map has no point."""
    points = sorted(points)
    if not points:
        return None
    omega = 2 * math.pi * variant.scene["excitation"]["frequency_Hz"]
    z2 = variant.scene["excitation"]["acceleration_m_s2"] / omega ** 2

    def mass(a):
        if a <= points[0][0] or len(points) == 1:
            return points[0][1]
        for (a0, m0), (a1, m1) in zip(points, points[1:]):
            if a <= a1:
                t = math.log(a / a0) / math.log(a1 / a0)
                return m0 + t * (m1 - m0)
        return points[-1][1]

    def residual(a):
        return 10 ** (link_transmissibility_dB(variant, mass(a)) / 20) * z2 - a

    lo, hi = points[0][0] / 2, points[-1][0] * 2
    grid = [lo * (hi / lo) ** (k / 1000) for k in range(1001)]
    for a, b in zip(grid, grid[1:]):
        if residual(a) * residual(b) <= 0:
            for _ in range(60):
                mid = 0.5 * (a + b)
                a, b = (mid, b) if residual(a) * residual(mid) > 0 else (a, mid)
            amplitude = 0.5 * (a + b)
            return link_transmissibility_dB(variant, 0.0) - link_transmissibility_dB(variant, mass(amplitude)), amplitude
    return None


def link_prediction_rows(by_sweep):
    """(variant job, baseline job, D predicted from the baseline's mass alone, (D, A) from
    the bed's map over amplitude, the map's point count) for each LINK_PREDICTIONS pair run
    so far."""
    rows = []
    for variant, baseline, mass, others in LINK_PREDICTIONS:
        v = next((j for j in by_sweep.get(variant, []) if j.result and j.series), None)
        b = next((j for j in by_sweep.get(baseline, []) if j.result and j.series and
                  (mass is None or abs((j.parameters.get("granules.mass_kg") or 0) - mass) < 1e-9)), None)
        if v is None or b is None:
            continue
        points = {}
        for j in [b] + [j for name in others for j in by_sweep.get(name, []) if j.result and j.series]:
            m = apparent_mass(j)
            points[round(j.value("link_amplitude_m"), 12)] = complex(m["in_phase_kg"], -m["dissipative_kg"])
        rows.append((v, b, predicted_under(b, v), predicted_from_map(list(points.items()), v), len(points)))
    return rows


def link_prediction_table(by_sweep):
    """The variant link's D predicted from the baseline bed's apparent mass, alone and as a
    map over amplitude, against the variant's own coupled run."""
    rows = ["| bed | baseline D (base-excited, dB) | its apparent mass: in phase / dissipative (kg) | "
            "two-isolator D from it alone (dB) | map over amplitude: points, predicted A (um), D (dB) | "
            "two-isolator run: A (um), D (dB) | map - run (dB) |",
            "|---|---|---|---|---|---|---|"]
    for v, b, alone, mapped, count in link_prediction_rows(by_sweep):
        m = apparent_mass(b)
        rows.append(f"| {b.value('granule_mass_kg'):.2f} kg, {b.value('granule_count'):,} granules | "
                    f"{fmt(b.value('damping_effect_dB'))} | {fmt(m['in_phase_kg'], 3)} / "
                    f"{fmt(m['dissipative_kg'], 3)} | {fmt(alone)} ({alone - v.value('damping_effect_dB'):+.2f}) | "
                    f"{count}, {fmt(mapped[1] * 1e6)}, {fmt(mapped[0])} | "
                    f"{fmt(v.value('link_amplitude_m') * 1e6)}, {fmt(v.value('damping_effect_dB'))} | "
                    f"{mapped[0] - v.value('damping_effect_dB'):+.3f} |")
    return rows


def with_link_of(job, scene_path):
    """The job's scene with the link of the scene file at scene_path: a job with no result,
    whose link closed form (link_transmissibility_dB) is that link's at the job's excitation."""
    with open(scene_path, encoding="utf-8") as f:
        link = json.load(f)["link"]
    scene = dict(job.scene, link=link)
    return Job({"identity": job.identity, "parameters": [], "scene_json": json.dumps(scene)},
               {"result_json": "{}", "series": [], "wall_time_s": 0})


def band_under_link_table(by_sweep, studies_dir, scene="paper-two-isolator.json"):
    """Fig. 11's band predicted under another link (examples/scenes/<scene>) at first order:
    each frequency's bed as its own base-excited run measured it (apparent_mass over the last
    10 cycles) put through that link's closed form at the same excitation (predicted_under),
    not run. The predicted link amplitude says how far from the measured one the bed would be
    moved, which the first order does not follow."""
    path = os.path.join(studies_dir, "..", "..", "scenes", scene)
    rows = ["| f (Hz) | the paper | ours, default link: D (dB), \\|Z1\\| (um) | apparent mass: in phase / "
            "dissipative (kg) | eq. (1) as printed: bare T (dB) | predicted T, D (dB) | predicted \\|Z1\\| (um) |",
            "|---|---|---|---|---|---|---|"]
    points = PAPER["fig11-frequency"]["points"]
    for j in sorted((j for j in by_sweep.get("paper-fig11-frequency", []) if j.result and j.series),
                    key=lambda j: j.scene["excitation"]["frequency_Hz"]):
        f = j.scene["excitation"]["frequency_Hz"]
        v = with_link_of(j, path)
        m = apparent_mass(j)
        bare = link_transmissibility_dB(v, 0.0)
        d = predicted_under(j, v)
        z2 = j.scene["excitation"]["acceleration_m_s2"] / (2 * math.pi * f) ** 2
        paper = points.get(int(f), {})
        rows.append(table_row([
            f"{f:g}", paper_D_cell(paper) if paper else "-",
            f"{fmt(j.value('damping_effect_dB'))}, {fmt(j.value('link_amplitude_m') * 1e6)}",
            f"{fmt(m['in_phase_kg'], 3)} / {fmt(m['dissipative_kg'], 3)}", fmt(bare),
            f"{fmt(bare - d)}, {fmt(d)}", fmt(10 ** ((bare - d) / 20) * z2 * 1e6)]))
    return rows


# Issue 35's run 4: the central bed on the prescribed rig at 230 Hz (rig-central.json), and
# the coupled central runs its map answers, each at RIG_AT_S of its series.
RIG = "paper-rig-central"
RIG_AT_S = 0.3
RIG_ANSWERS = [("our default link", CENTRAL), ("eq. (1) as printed", "paper-link-two-isolator-central")]


def rig_points(by_sweep):
    """The rig runs of the central bed as (link amplitude m, acceleration m/s^2, apparent
    mass, the run), in order of amplitude: M = F / (w^2 Z) over the last 10 cycles, Z the
    rig's (prescribed) displacement."""
    out = []
    for j in by_sweep.get(RIG, []):
        m = apparent_mass(j) if j.result and j.series else None
        if m is None:
            continue
        f = j.scene["excitation"]["frequency_Hz"]
        a = j.scene["excitation"]["acceleration_m_s2"]
        out.append((a / (2 * math.pi * f) ** 2, a, complex(m["in_phase_kg"], -m["dissipative_kg"]), j))
    return sorted(out, key=lambda p: p[0])


def rig_table(by_sweep):
    """The bed's apparent mass on the rig, and each coupled central run against the map of
    those points (predicted_from_map, the design-curve fast path), both at RIG_AT_S."""
    points = rig_points(by_sweep)
    if not points:
        return [f"The rig runs (`{RIG}`) have not run yet (`scripts/paper_study.sh rig-central`)."]
    rows = ["| on the rig at 230 Hz | link acceleration (m/s^2) | \\|Z\\| (um) | apparent mass: in phase / "
            "dissipative (kg) | window spread (kg) |", "|---|---|---|---|---|"]
    for z, a, m, j in points:
        spread = j.value("apparent_mass_spread_kg")
        rows.append(f"| `{RIG}` | {a:g} | {fmt(z * 1e6)} | {fmt(m.real, 3)} / {fmt(-m.imag, 3)} | "
                    f"{fmt(spread, 3) if spread is not None else '-'} |")
    rows += ["", "| coupled run at 0.3 s (sweep) | its link: acceleration (m/s^2), \\|Z1\\| (um) | "
                 "its own apparent mass (kg) | D run (dB) | the rig's map: \\|Z1\\| (um), D (dB) | "
                 "map - run (dB) |", "|---|---|---|---|---|---|"]
    for label, sweep in RIG_ANSWERS:
        v = next((j for j in by_sweep.get(sweep, []) if j.result and j.series), None)
        w = at_time(v, RIG_AT_S) if v else None
        if w is None:
            continue
        omega = 2 * math.pi * v.scene["excitation"]["frequency_Hz"]
        mapped = predicted_from_map([(z, m) for z, _, m, _ in points], v)
        inside = points[0][0] <= w["Z1"] <= points[-1][0]
        cell = (f"{fmt(mapped[1] * 1e6)}, {fmt(mapped[0])}" if mapped else "-")
        diff = (f"{mapped[0] - w['D']:+.2f}" if mapped else "-") + ("" if inside else " (outside the rig's range)")
        rows.append(f"| {label} (`{sweep}`) | {fmt(w['Z1'] * omega ** 2)}, {fmt(w['Z1'] * 1e6)} | "
                    f"{fmt(w['in_phase_kg'], 3)} / {fmt(w['dissipative_kg'], 3)} | {fmt(w['D'])} | "
                    f"{cell} | {diff} |")
    return rows


def central_table(by_sweep):
    """The central job beside the paper's values (docs/paper.md "The central job")."""
    central = [j for j in by_sweep.get(CENTRAL, []) if j.result]
    if not central:
        return ["The central job has not run yet (`scripts/paper_study.sh 00-central`)."]
    j = central[0]
    force = j.value("contact_force_amplitude_N")
    d = d_over_time(j, [0.1, 0.3, 0.5]) if j.series else [None] * 3
    shares = surface_shares(force)
    paper = PAPER["fig11-frequency"]["points"][230]  # the paper's central point
    rows = [
        ("damping effect D (dB)", f"**{fmt(j.value('damping_effect_dB'))}**", fmt(paper["D"], 1)),
        ("transmissibility T (dB)", fmt(j.value("transmissibility_dB")), fmt(paper["T"], 1)),
        ("D of the same mass moving rigidly with the link (closed form, dB)",
         fmt(j.value("rigid_mass_damping_effect_dB")), "-"),
        ("D beyond dead mass (\"dissipative\", dB)", f"**{fmt(j.value('dissipative_damping_effect_dB'))}**", "-"),
        ("total contact force amplitude (N)", fmt(force["total"], 1), fmt(FIG8_TOTAL_FORCE_N[0.5], 1)),
        ("share of the force on the bottom of the link (the bore wall)",
         f"{fmt(shares['wall'])} ({fmt(force['wall'], 1)} N of the summed {fmt(shares['summed'], 1)} N; "
         f"the end caps {fmt(shares['floor'])} and {fmt(shares['ceiling'])})",
         "more than half"),
        ("link amplitude \\|Z1\\| (um)", fmt(j.value("link_amplitude_m") * 1e6),
         fmt(FIG9_LINK_AMPLITUDE_UM[0.5])),
        ("D at 0.1 / 0.3 / 0.5 s (dB)", " / ".join(fmt(x) for x in d),
         "grows, saturating near 0.5 s"),
    ]
    lines = [table_row([f"quantity at {j.scene['excitation']['frequency_Hz']:g} Hz, "
                        f"{j.scene['excitation']['acceleration_m_s2']:g} m/s^2, "
                        f"t = {j.scene['numerics']['duration_s']:g} s", "ours", "the paper"]),
             "|---|---|---|"]
    return lines + [table_row(r) for r in rows]


def packing_table(by_sweep, mass_kg=2.175):
    """Fig. 12's lattice and poured jobs of one mass side by side (docs/paper.md "a poured
    3 mm bed damps more")."""
    header = [f"{mass_kg:g} kg, 0.5 s", "D (dB)", "D rigid mass (dB)", "in phase (kg)", "dissipative (kg)",
              "potential energy released (mJ)", "D at 0.1 / 0.3 / 0.5 s (dB)"]
    lines = [table_row(header), "|" + "---|" * len(header)]
    for label, sweep in (("lattice (Fig. 12's job)", "paper-fig12-mass"), ("poured", PAPER["fig12-mass"]["poured"])):
        j = next((j for j in by_sweep.get(sweep, []) if j.parameters.get("granules.mass_kg") == mass_kg), None)
        if not (j and j.result and j.series):
            lines.append(table_row([label, "not run"] + [""] * (len(header) - 2)))
            continue
        m = apparent_mass(j)
        gravity_J = (j.value("energy") or {}).get("work_by_gravity_J")
        d = f"**{fmt(j.value('damping_effect_dB'))}**" if label == "poured" else fmt(j.value("damping_effect_dB"))
        lines.append(table_row([label, d, fmt(j.value("rigid_mass_damping_effect_dB")),
                                fmt(m["in_phase_kg"]), fmt(m["dissipative_kg"]),
                                fmt(gravity_J * 1e3 if gravity_J is not None else None),
                                " / ".join(fmt(x) for x in d_over_time(j, [0.1, 0.3, 0.5]))]))
    return lines


def time_figures(by_sweep, svg_dir):
    """Figs. 8, 9 and 10 from the series of the central job and the Fig. 10 sweep."""
    lines = []
    central = [j for j in by_sweep.get(CENTRAL, []) if j.result and j.series]
    times = [round(0.05 * k, 2) for k in range(1, 11)]
    if not central:
        lines.append("### Figs. 8 and 9: not run yet (`scripts/paper_study.sh 00-central`)")
        lines.append("")
    else:
        j = central[0]
        w = windowed(j, 10, times)
        lines.append("### Fig. 8: contact force amplitude over time (central job)")
        lines.append("")
        lines.append("| t (s) | total ours (N) | total paper (N) | floor (N) | ceiling (N) | wall (N) | wall share of the sum |")
        lines.append("|---|---|---|---|---|---|---|")
        for t in sorted(w):
            v = w[t]
            shares = surface_shares(v)
            share = shares["wall"] if shares else None
            lines.append(f"| {t:g} | {fmt(v['total'])} | {fmt(FIG8_TOTAL_FORCE_N.get(t), 1)} | {fmt(v['floor'])} | "
                         f"{fmt(v['ceiling'])} | {fmt(v['wall'])} | {fmt(share)} |")
        lines.append("")
        lines.append("Amplitudes at the drive frequency, fitted over the 10 cycles ending at t.")
        caps = end_cap_contact(j)
        lines.append("")
        lines.append(f"The end caps over the last 10 cycles: the floor carries force at "
                     f"{fmt(caps['floor']['in_contact'])} of the samples and the ceiling at "
                     f"{fmt(caps['ceiling']['in_contact'])}, a mean of {fmt(caps['floor']['mean_N'])} and "
                     f"{fmt(caps['ceiling']['mean_N'])} N (the paper: \"Instantaneous contact force acts "
                     f"occasionally between the granules and the floor or ceiling\"; the rest of its total is "
                     f"on \"the bottom of the link\", the bore wall here).")
        svg_plot("Paper Fig. 8: contact force amplitude", "time t (s)", "force amplitude (N)",
                 [("total (DEM)", [(t, w[t]["total"]) for t in w], "#36c", False),
                  ("floor (DEM)", [(t, w[t]["floor"]) for t in w], "#393", True),
                  ("wall (DEM)", [(t, w[t]["wall"]) for t in w], "#999", True)],
                 [("paper total", list(FIG8_TOTAL_FORCE_N.items()), "#c33")], f"{svg_dir}/fig08-force.svg")
        lines.append("![fig08](paper/fig08-force.svg)")
        lines.append("")
        lines.append("### Fig. 9: link amplitude over time (central job)")
        lines.append("")
        lines.append("| t (s) | \\|Z1\\| ours (um) | \\|Z1\\| paper (um) | \\|Z2\\| (um) |")
        lines.append("|---|---|---|---|")
        for t in sorted(w):
            lines.append(f"| {t:g} | {w[t]['Z1'] * 1e6:.3f} | {fmt(FIG9_LINK_AMPLITUDE_UM.get(t))} | "
                         f"{w[t]['Z2'] * 1e6:.3f} |")
        lines.append("")
    lines.append("### Fig. 10: damping effect over time")
    lines.append("")
    curves = []
    # (label, job, poured): the lattice's masses, then Fig. 12's poured beds, dashed.
    jobs = [(f"{PAPER_FULL_MASS_KG:g} kg", j, False) for j in central]
    jobs += [(f"{j.parameters.get('granules.mass_kg'):g} kg", j, False)
             for j in by_sweep.get("paper-fig10-time", [])]
    jobs += sorted(((f"{j.parameters.get('granules.mass_kg'):g} kg poured", j, True)
                    for j in by_sweep.get(PAPER["fig12-mass"]["poured"], []) if j.result and j.series),
                   key=lambda x: x[1].parameters.get("granules.mass_kg"))
    header = table_row(["t (s)"] + [f"D at {label} (dB)" for label, _, _ in jobs])
    if not any(j.result for _, j, _ in jobs):
        lines.append("Not run yet (`scripts/paper_study.sh 00-central` and `fig10-time`).")
        return lines
    table = {}
    for label, j, poured in jobs:
        if not (j.result and j.series):
            continue
        pts = [(t, d) for t, d in zip(times, d_over_time(j, times)) if d is not None]
        curves.append((f"{label} (DEM)", pts, poured))
        for t, d in pts:
            table.setdefault(t, {})[label] = d
    lines.append(header)
    lines.append("|---|" + "---|" * len(jobs))
    for t in sorted(table):
        lines.append(table_row([f"{t:g}"] + [fmt(table[t].get(label)) for label, _, _ in jobs]))
    lines.append("")
    lines.append("The paper: the effect depends on time and saturates at about 0.5 s; at 0.5 s it is "
                 "4.6 dB at 2.9 kg and 1.8 dB at 1.45 kg (Fig. 12's values). Ours: the lattice's "
                 "beds and, dashed, Fig. 12's poured ones.")
    # One colour per mass, whichever bed: a poured curve is dashed in its mass's colour.
    colours = ["#36c", "#393", "#c93", "#639", "#999"]
    masses = list(dict.fromkeys(label.split(" kg")[0] for label, _, _ in curves))
    svg_plot("Paper Fig. 10: damping effect over time", "time t (s)", "damping effect D (dB)",
             [(label, pts, colours[masses.index(label.split(" kg")[0]) % 5], poured)
              for label, pts, poured in curves],
             [("paper at 0.5 s", [(0.5, d) for d in FIG10_FINAL_D_DB.values() if d is not None], "#c33")],
             f"{svg_dir}/fig10-time.svg")
    lines.append("![fig10](paper/fig10-time.svg)")
    return lines


def bed_response(by_sweep):
    """One row per job of the paper scene with a series (figures and the accuracy study's
    knobs): its damping effect beside the bed's apparent mass, split into the part moving
    with the link and the dissipative part (apparent_mass)."""
    rows, seen = [], set()
    for name in sorted(by_sweep):
        if not (name.startswith("paper-") or name.startswith("study-paper")):
            continue
        # A sweep of repeats (the scatter) tells its jobs apart by the seed.
        repeats = len({jj.scene["numerics"]["seed"] for jj in by_sweep[name]}) > 1
        for j in by_sweep[name]:
            if j.identity in seen or not (j.result and j.series):
                continue
            seen.add(j.identity)
            m = apparent_mass(j)
            split = mass_and_dissipation_dB(j, m)
            caps = end_cap_contact(j)
            knobs = ", ".join([f"{k.split('.')[-1]} {j.parameters[k]:g}" for k in j.axes
                               if k in j.parameters and k != "numerics.seed"] +
                              ([f"seed {j.scene['numerics']['seed']}"] if repeats else []))
            label = name.removeprefix("study-").removeprefix("paper-") + (f" ({knobs})" if knobs else "")
            bed_kg = j.value("granule_mass_kg")
            energy = j.value("energy") or {}
            gravity_J, link_J = energy.get("work_by_gravity_J"), energy.get("work_by_link_J")
            duration_s = j.scene["numerics"]["duration_s"]
            omega = 2 * math.pi * j.scene["excitation"]["frequency_Hz"]
            rows.append(((j.scene["granules"].get("packing", "lattice"), bed_kg, label), [
                label, j.scene["granules"].get("packing", "lattice"), fmt(bed_kg),
                fmt(omega ** 2 * j.value("link_amplitude_m")),
                fmt(j.value("damping_effect_dB")), fmt(j.value("rigid_mass_damping_effect_dB")),
                fmt(m["in_phase_kg"]), fmt(m["in_phase_kg"] / bed_kg), fmt(m["dissipative_kg"]),
                fmt(split["rebuilt"]) if split else "-",
                split_cell(split),
                fmt(m["power_W"] * 1e3), fmt(link_J / duration_s * 1e3 if link_J is not None else None),
                fmt(gravity_J * 1e3 if gravity_J is not None else None),
                f"{fmt(caps['floor']['in_contact'])} / {fmt(caps['ceiling']['in_contact'])}"]))
    if not rows:
        return []
    header = ["job (sweep, swept values)", "packing", "bed (kg)", "link acceleration (m/s^2)",
              "D (dB)", "D rigid mass (dB)",
              "apparent mass in phase (kg)", "in phase / bed", "apparent mass dissipative (kg)",
              "D rebuilt from the apparent mass (dB)", "D from in-phase mass / dissipation (dB)",
              "power into the bed (mW)", "link's work / duration (mW)",
              "potential energy released while shaken (mJ)", "end caps in contact, floor / ceiling"]
    lines = ["### How each bed acts on the link", "",
             "The bed's apparent mass m = F / (w^2 Z1) over the last 10 drive cycles of each job's "
             "series (F the force the granules exert on the link along its axis, Z1 the link's "
             "displacement): a bed moving rigidly with the link would give its own mass, all in "
             "phase; the dissipative (quadrature) part is what it turns into heat, the power "
             "(w^3 \\|Z1\\|^2 / 2) x that part, which the engine's own energy balance checks: the "
             "work the link did on the granules over the run, per second, is the mean of a power "
             "that grows to the last 10 cycles' value. Put into the link's closed form (the in-phase "
             "part added to the link's mass, the dissipative part w x it added to its damping) the "
             "apparent mass gives D back (\"rebuilt\"), and each part alone tells what it does: "
             "\"D from in-phase mass / dissipation\" (the two need not add up to D: the closed form "
             "is not linear in them). At 230 Hz the calibrated link is at its own resonance, "
             "where both parts lower the transmissibility, so D alone cannot tell mass from "
             "dissipation. \"Potential energy released\" is the bed's compaction: the work gravity "
             "did on it during the shaking. The last column is the share of the series' samples "
             "over the last 10 cycles at which each end cap carries any force. The link's "
             "acceleration amplitude is w^2 \\|Z1\\|; a bed held "
             "to the bore by friction alone can follow it up to mu1 g (2.9 m/s^2 at mu1 = 0.3).", "",
             table_row(header), "|" + "---|" * len(header)]
    lines += [table_row(cells) for _, cells in sorted(rows, key=lambda r: (r[0][0], r[0][1] or 0, r[0][2]))]
    return lines


def progress(by_sweep, studies_dir):
    """What of the swept figures has run, from the export: one line, the figures' points
    (their sweep files' values and the central job, Fig. 12's poured beds with them) with a
    finished job against all of them, and the values still missing, figure by figure. The
    page states the study's progress here only, so that it cannot go stale."""
    done, total, missing = 0, 0, []
    for name in PAPER:
        sets = [(name, figure_rows(name, by_sweep, studies_dir))]
        if PAPER[name].get("poured"):
            sets.append((PAPER[name]["poured"][len("paper-"):], second_bed_rows(name, by_sweep, studies_dir)))
        for label, points in sets:
            left = sorted(k for k, j in points.items() if not (j and j.result))
            done += len(points) - len(left)
            total += len(points)
            if left:
                missing.append(f"{label} ({', '.join(f'{k:g}' for k in left)})")
    line = f"**Progress: {done} of the swept figures' {total} points have run** (the central job counted once per figure)"
    return [line + (f"; not run yet: {'; '.join(missing)}." if missing else "; every point has run.")]


def render(by_sweep, svg_dir, studies_dir):
    scatter = scatter_of(by_sweep)
    out = progress(by_sweep, studies_dir) + [""]
    out += time_figures(by_sweep, svg_dir)
    out.append("")
    for name in PAPER:
        out.append(f"### {name.split('-')[0].replace('fig', 'Fig. ')}: {PAPER[name]['axis']}")
        out.append("")
        out.extend(swept_figure(name, by_sweep, svg_dir, scatter, studies_dir))
        out.append("")
    response = bed_response(by_sweep)
    if response:
        out.extend(response + [""])
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("exports", nargs="*")
    parser.add_argument("--doc", help="rewrite the generated part of this markdown file")
    parser.add_argument("--svg-dir", default="docs/paper")
    parser.add_argument("--studies", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                          "..", "examples", "studies", "paper"),
                        help="the folder of the paper's sweep files (what each figure asks for)")
    args = parser.parse_args()
    by_sweep = load(args.exports)
    os.makedirs(args.svg_dir, exist_ok=True)
    text = "\n".join(render(by_sweep, args.svg_dir, args.studies)) + "\n"
    if not args.doc:
        sys.stdout.write(text)
        return
    accuracy_study.replace_block(args.doc, "<!-- figures: begin -->", "<!-- figures: end -->", text)
    # The prose sections' tables, where the page has a block for them.
    with open(args.doc, encoding="utf-8") as f:
        doc = f.read()  # only to see which blocks the page has; replace_block rereads it
    tables = {name: (lambda name=name: mechanism_table(name, by_sweep, args.studies))
              for name in list(PAPER) + [PAPER[f]["poured"][len("paper-"):] for f in PAPER if PAPER[f].get("poured")]}
    tables["central"] = lambda: central_table(by_sweep)
    tables["verdict"] = lambda: verdict_table(by_sweep)
    tables["pressed"] = lambda: pressed_table(by_sweep)
    tables["force-reading"] = lambda: force_reading_table(by_sweep)
    tables["fig11-two-isolator-predicted"] = lambda: band_under_link_table(by_sweep, args.studies)
    tables["rig-central"] = lambda: rig_table(by_sweep)
    tables["link-prediction"] = lambda: link_prediction_table(by_sweep)
    tables["packing-2.175kg"] = lambda: packing_table(by_sweep)
    tables["cost-measured"] = lambda: cost_table(by_sweep)
    for name, draw in tables.items():
        begin, end = mechanism_markers(name)
        if begin in doc:
            accuracy_study.replace_block(args.doc, begin, end, "\n".join(draw()) + "\n")


def mechanism_markers(name):
    """The marker lines of a figure's prose table in docs/paper.md (mechanism_table)."""
    return f"<!-- table {name}: begin -->", f"<!-- table {name}: end -->"


if __name__ == "__main__":
    main()
