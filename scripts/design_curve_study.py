#!/usr/bin/env python3
"""The validation and cost tables of docs/design-curves.md, from a results store.

    scripts/design_curve_study.py STORE [--granudamp build/app/granudamp] [--map ID ...]
        [--doc docs/design-curves.md]

For each stored map (all, or the --map ids) and for the smaller maps made from it by
keeping part of its grid (every other acceleration; the end frequencies and the middle
one), every coupled DEM run of the map's bed in the store is predicted by
`granudamp predict` from the map at its own link and excitation (the branch nearest the
run's link amplitude, as `granudamp validate-map` takes it), and the tables say per run the
coupled and the predicted damping effect and their difference, per map the largest and
the RMS difference, the seed scatter of the coupled runs beside them, and what the map and
the runs cost in wall time. With --doc, the part of the page between
`<!-- design-curve-study: begin -->` and `<!-- design-curve-study: end -->` is rewritten.

The same bed (granules, packing, bore, walls; docs/design-curves.md "The fast path") is
found as `validate-map` finds it; the full map's figures equal `validate-map`'s. Plain
Python 3 standard library.
"""
import argparse
import json
import math
import os
import sqlite3
import statistics
import subprocess
import sys
import tempfile


def maps_of(db, ids):
    rows = db.execute("SELECT id, map_json FROM design_maps ORDER BY id").fetchall()
    return [(i, json.loads(text)) for i, text in rows if not ids or i in ids]


def validation(granudamp, store, map_id):
    out = subprocess.run([granudamp, "validate-map", "--db", store, "--map", str(map_id)],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def sub_map(doc, frequencies, accelerations):
    """The map with only the grid points on the given axes: what a coarser
    characterisation of the same bed would have measured there (the same runs)."""
    sub = dict(doc)
    sub["frequencies_Hz"] = frequencies
    sub["accelerations_m_s2"] = accelerations
    sub["points"] = [p for p in doc["points"]
                     if p["frequency_Hz"] in frequencies and p["acceleration_m_s2"] in accelerations]
    sub["wall_time_s"] = sum(p.get("wall_time_s", 0) for p in sub["points"])
    return sub


def predicted(granudamp, scene_json, map_file, coupled_amplitude_m):
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        f.write(scene_json)
        scene = f.name
    try:
        run = subprocess.run([granudamp, "predict", scene, "--map", map_file],
                             capture_output=True, text=True)
    finally:
        os.unlink(scene)
    if run.returncode != 0:
        return None
    answer = json.loads(run.stdout)
    return min(answer["branches"],
               key=lambda b: abs(math.log(b["link_amplitude_m"] / coupled_amplitude_m)))


def number(x, digits=3):
    return "-" if x is None else f"{x:.{digits}f}"


def study(store, granudamp, ids):
    db = sqlite3.connect(f"file:{store}?mode=ro", uri=True)
    lines = []
    for map_id, doc in maps_of(db, ids):
        v = validation(granudamp, store, map_id)
        fs, accs = doc["frequencies_Hz"], doc["accelerations_m_s2"]
        variants = [("the map", fs, accs)]
        # Part of a continuation's grid is not what a smaller continuation would have
        # measured (its points came on the way through the whole grid): no coarser maps.
        if len(accs) > 2 and not doc.get("continuation"):
            variants.append(("every other acceleration", fs, accs[::2] if len(accs) % 2 else accs[::2] + [accs[-1]]))
        if len(fs) > 3 and not doc.get("continuation"):
            variants.append(("three frequencies", [fs[0], fs[len(fs) // 2], fs[-1]], accs))
        runs = {}
        for p in v["points"]:
            job = p["job_id"]
            scene_json, = db.execute("SELECT scene_json FROM jobs WHERE id = ?", (job,)).fetchone()
            runs[job] = (p, json.loads(scene_json))
        table = {}
        with tempfile.TemporaryDirectory() as tmp:
            for name, vf, va in variants:
                path = os.path.join(tmp, "map.json")
                with open(path, "w") as f:
                    json.dump(sub_map(doc, vf, va), f)
                for job, (p, scene) in runs.items():
                    b = predicted(granudamp, json.dumps(scene), path, p["coupled_link_amplitude_m"])
                    table[(name, job)] = None if b is None else b["damping_effect_dB"]
        bed = doc["bed"]
        stop = bed["numerics"].get("stop")
        how = (f"by continuation, at most {bed['numerics']['duration_s']} s a step"
               if doc.get("continuation") else f"{bed['numerics']['duration_s']} s a point")
        if doc.get("step_s"):
            how = (f"by continuation, the first step {bed['numerics']['duration_s']} s, each after "
                   f"it {doc['step_s']} s")
        if stop:
            how += (f", stopped when steady ({stop['tolerance_dB']} dB over {stop['window_cycles']} "
                    f"cycles, at least {stop['min_duration_s']} s)")
        lines.append(f"### Map {map_id}: {len(fs)} frequencies x {len(accs)} link accelerations, {how}")
        lines.append("")
        lines.append(f"Grid {fs} Hz x {accs} m/s^2; {doc['granule_count']} granules "
                     f"({doc['granule_mass_kg']:.3f} kg); the map took {doc['wall_time_s']:.0f} s of "
                     f"wall time, the {v['compared']} coupled runs it answers "
                     f"{v['coupled_wall_time_s']:.0f} s.")
        lines.append("")
        head = "| job | link | f (Hz) | base a (m/s^2) | seed | coupled D (dB) | " + \
               " | ".join(f"{n}: D, error (dB)" for n, _, _ in variants) + " |"
        lines.append(head)
        lines.append("|" + "---|" * (6 + len(variants)))
        errors = {n: [] for n, _, _ in variants}
        groups = {}
        for job, (p, scene) in runs.items():
            link = f"{scene['link']['model']} {scene['link']['mass_kg']:g} kg"
            cells = []
            for n, _, _ in variants:
                d = table[(n, job)]
                if d is None:
                    cells.append("outside")
                else:
                    e = d - p["coupled_damping_effect_dB"]
                    errors[n].append(e)
                    cells.append(f"{d:.3f}, {e:+.3f}")
            groups.setdefault((link, p["frequency_Hz"], p["acceleration_m_s2"]), []).append(
                p["coupled_damping_effect_dB"])
            lines.append(f"| {job} | {link} | {p['frequency_Hz']:g} | {p['acceleration_m_s2']:g} | "
                         f"{scene['numerics']['seed']} | {p['coupled_damping_effect_dB']:.3f} | "
                         + " | ".join(cells) + " |")
        lines.append("")
        hysteresis = [p["hysteresis_kg"] for p in doc["points"] if p.get("hysteresis_kg") is not None]
        if hysteresis:
            spread = [p["uncertainty_kg"] for p in doc["points"] if p.get("uncertainty_kg") is not None]
            stopped = [p["stop"]["time_s"] for p in doc["points"]]
            lines.append(f"Hysteresis (|M stepping down - M stepping up|, {len(hysteresis)} points "
                         f"visited twice): median {statistics.median(hysteresis):.4f} kg, largest "
                         f"{max(hysteresis):.4f} kg; the points' window-to-window spread: median "
                         + (f"{statistics.median(spread):.4f} kg" if spread else "-") +
                         f". Each step on the way up lasted {min(stopped):.3f}-{max(stopped):.3f} s "
                         f"(median {statistics.median(stopped):.3f}).")
            lines.append("")
        scatter = [statistics.stdev(g) for g in groups.values() if len(g) > 1]
        lines.append("| map | points | rig excitation (s) | wall time (s) | runs answered | "
                     "largest error (dB) | RMS error (dB) |")
        lines.append("|---|---|---|---|---|---|---|")
        for n, vf, va in variants:
            e = errors[n]
            sub = sub_map(doc, vf, va)
            whole = n == "the map"
            # The map's own total where it has one (a continuation's ways down are in it);
            # else its points' (independent runs: each point is its whole cost).
            excitation = doc.get("excitation_s") if whole else None
            if excitation is None and not doc.get("continuation"):
                excitation = sum(p["stop"]["time_s"] for p in sub["points"])
            wall = doc["wall_time_s"] if whole else sub["wall_time_s"]
            lines.append(f"| {n} | {len(sub['points'])} | {number(excitation, 1)} | {wall:.0f} | {len(e)} | "
                         f"{number(max(map(abs, e)) if e else None)} | "
                         f"{number(math.sqrt(sum(x * x for x in e) / len(e)) if e else None)} |")
        lines.append("")
        if scatter:
            lines.append(f"The coupled runs' own seed scatter (standard deviation over the seeds of "
                         f"one point, {len(scatter)} points): median {statistics.median(scatter):.3f} dB, "
                         f"largest {max(scatter):.3f} dB.")
            lines.append("")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("store")
    parser.add_argument("--granudamp", default="build/app/granudamp")
    parser.add_argument("--map", type=int, action="append", default=[])
    parser.add_argument("--doc")
    args = parser.parse_args()
    text = study(args.store, args.granudamp, args.map)
    if not args.doc:
        print(text)
        return 0
    begin, end = "<!-- design-curve-study: begin -->", "<!-- design-curve-study: end -->"
    with open(args.doc) as f:
        page = f.read()
    if begin not in page or end not in page:
        sys.exit(f"{args.doc}: no {begin} ... {end} markers")
    head, rest = page.split(begin, 1)
    _, tail = rest.split(end, 1)
    with open(args.doc, "w") as f:
        f.write(head + begin + "\n" + text + "\n" + end + tail)
    return 0


if __name__ == "__main__":
    sys.exit(main())
