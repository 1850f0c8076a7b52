#!/usr/bin/env python3
"""Tables and the error-vs-wall-time plot of the accuracy study (docs/accuracy.md).

    scripts/accuracy_study.py examples/studies/results/*.jsonl.gz \
        --markdown docs/accuracy-tables.md --svg docs/accuracy-quick.svg

Reads `granudamp export` files (JSON lines, plain or gzip). The study's sweeps are named
`study-<scene>-<knob>` (examples/studies/): `study-<scene>-reference` holds the reference
settings over several seeds (random packings), every other one changes one knob of the
reference, on seed 1 unless it says otherwise. For each job the error is the absolute
difference of its damping effect (and of its transmissibility) from the reference job with
the same seed, beside the reference's seed-to-seed scatter (sample standard deviation):
an error below the scatter is below the noise floor of one packing.

Plain Python 3 standard library, no plotting package.
"""
import argparse
import gzip
import json
import math
import os
import statistics
import sys


def read_export(path):
    with open(path, "rb") as f:
        gzipped = f.read(2) == b"\x1f\x8b"
    opener = gzip.open if gzipped else open
    sweeps, jobs, results = {}, [], {}
    with opener(path, "rt", encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            record = json.loads(line)
            if number == 1:
                if record.get("format") != "granudamp-export":
                    sys.exit(f"{path}: not a granudamp export")
                continue
            if "sweep" in record:
                s = record["sweep"]
                axes = json.loads(s["description_json"]).get("axes", [])
                sweeps[(path, s["id"])] = (s["name"], [a["path"] for a in axes])
            elif "job" in record:
                jobs.append((path, record["job"]))
            elif "result" in record:
                r = record["result"]
                results[r["identity"]] = r
    return sweeps, jobs, results


class Job:
    def __init__(self, sweep, axes, job, result):
        self.sweep = sweep
        self.axes = axes
        self.scene = json.loads(job["scene_json"])
        self.parameters = job["parameters"]
        self.result = json.loads(result["result_json"]) if result else None
        self.wall_time_s = result["wall_time_s"] if result else None
        self.seed = self.scene["numerics"]["seed"]

    @property
    def knob(self):
        """The swept value(s) of the job, as text (seed left out)."""
        values = [f"{p.split('.')[-1]} = {v:g}" for p, v in self.parameters
                  if p in self.axes and p != "numerics.seed"]
        return ", ".join(values) if values else "(reference settings)"

    def knob_against(self, reference):
        """The knob as text: the swept value(s), then the scene fields the sweep sets (not
        sweeps) that differ from `reference`'s, seed left out. A sweep that sets its knob
        reads e.g. "integrator = symplectic-euler"; one that sweeps E at the automatic step
        "youngs_modulus_Pa = 1.4e+09, time_step_s = auto", not as if E alone had changed."""
        if reference is None:
            return self.knob
        def leaves(node, path=""):
            if isinstance(node, dict):
                for k, v in node.items():
                    yield from leaves(v, f"{path}.{k}" if path else k)
            else:
                yield path, node
        ours, theirs = dict(leaves(self.scene)), dict(leaves(reference.scene))
        differ = [f"{p.split('.')[-1]} = {v:g}" if isinstance(v, float) else f"{p.split('.')[-1]} = {v}"
                  for p, v in sorted(ours.items())
                  if p != "numerics.seed" and p not in self.axes and theirs.get(p, None) != v]
        swept = [] if self.knob == "(reference settings)" else [self.knob]
        return ", ".join(swept + differ) or self.knob

    def value(self, name):
        return self.result[name] if self.result else None

    @property
    def particle_steps(self):
        """Granules x steps of settling and excitation: the job's cost on any machine (a
        job whose settled bed another job made still counts that bed's steps)."""
        return self.result["granule_count"] * self.result["steps"] if self.result else None


def load(paths):
    sweeps, jobs, results = {}, [], {}
    for path in paths:
        s, j, r = read_export(path)
        sweeps.update(s)
        jobs.extend(j)
        results.update(r)
    # A sweep file edited later is a second sweep of the same name: its jobs join the first's,
    # and a job both hold (the same identity) counts once, with its result if either has it.
    by_sweep, seen = {}, {}
    for path, job in jobs:
        name, axes = sweeps[(path, job["sweep"])]
        j = Job(name, axes, job, results.get(job["identity"]))
        key = (name, job["identity"])
        if key in seen:
            if j.result and not seen[key].result:
                by_sweep[name][by_sweep[name].index(seen[key])] = j
                seen[key] = j
            continue
        seen[key] = j
        by_sweep.setdefault(name, []).append(j)
    return by_sweep


def finest(jobs, key):
    """Of the finished jobs, the finest for each key: the longest excitation, then the
    smallest time step (the reference when a sweep was redefined to a longer run)."""
    out = {}
    for j in jobs:
        if not j.result:
            continue
        k = key(j)
        rank = (j.scene["numerics"]["duration_s"], -j.result["time_step_s"])
        if k not in out or rank > out[k][0]:
            out[k] = (rank, j)
    return {k: v[1] for k, v in out.items()}


def fmt(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.{digits}f}"


def median_rate(by_sweep):
    """The median particle_steps_per_s of the DEM jobs: one core of the study's machine."""
    pps = sorted(j.result["particle_steps_per_s"] for jobs in by_sweep.values() for j in jobs
                 if j.result and j.result.get("granule_count", 0) > 0)
    return pps[len(pps) // 2] if pps else 0, len(pps)


def seed_scatter(by_sweep, scene="quick"):
    """The seed-to-seed scatter (sample standard deviation) of the damping effect: over the
    reference's seeds where it has several, else over the `seeds` sweep (the same scene at
    the automatic step over several random packings); None if neither has two."""
    for knob in ("reference", "seeds"):
        effects = [j.value("damping_effect_dB")
                   for j in finest(by_sweep.get(f"study-{scene}-{knob}", []), lambda j: j.seed).values()]
        if len(effects) > 1:
            return statistics.stdev(effects), knob, len(effects)
    return None, None, 0


REFERENCE_LABEL = "reference (seed 1)"  # the plot's point of the reference itself


def study_tables(by_sweep, scene):
    prefix = f"study-{scene}-"
    ref_by_seed = finest(by_sweep.get(prefix + "reference", []), lambda j: j.seed)
    reference = list(ref_by_seed.values())
    if not reference:
        return None, []
    effects = [j.value("damping_effect_dB") for j in reference]
    trans = [j.value("transmissibility_dB") for j in reference]
    scatter, scatter_from, scatter_n = seed_scatter(by_sweep, scene)
    if scatter is None:
        scatter, scatter_from, scatter_n = seed_scatter(by_sweep)
    lines = [f"### Scene `{scene}`: reference ({len(reference)} seeds)", ""]
    lines.append("| seed | transmissibility_dB | damping_effect_dB | dissipative_damping_effect_dB "
                 "| steady state | particle-steps | wall_time_s |")
    lines.append("|---|---|---|---|---|---|---|")
    for j in sorted(reference, key=lambda j: j.seed):
        lines.append(f"| {j.seed} | {fmt(j.value('transmissibility_dB'))} | "
                     f"{fmt(j.value('damping_effect_dB'))} | "
                     f"{fmt(j.value('dissipative_damping_effect_dB'))} | "
                     f"{fmt(j.result['steady_state']['reached'])} | {j.particle_steps:.3g} | "
                     f"{fmt(j.wall_time_s, 1)} |")
    lines.append("")
    spread = (f"seed-to-seed scatter (sample standard deviation over the {scatter_n} packings "
              f"of the `{scatter_from}` sweep) {fmt(scatter)} dB" if scatter is not None else
              "no seed-to-seed scatter in this export (one packing; a lattice bed does not "
              "depend on the seed)")
    lines.append(f"Mean damping effect {statistics.mean(effects):.3f} dB; {spread}; mean transmissibility "
                 f"{statistics.mean(trans):.3f} dB; rigid-mass effect "
                 f"{reference[0].value('rigid_mass_damping_effect_dB'):.3f} dB.")
    lines.append("")
    points = []  # (wall time, error, label) for the plot
    for name in sorted(by_sweep):
        if not name.startswith(prefix) or name == prefix + "reference":
            continue
        knob = name[len(prefix):]
        lines.append(f"#### Knob `{knob}`")
        lines.append("")
        lines.append("| setting | seed | damping_effect_dB | error dB (effect) | error dB "
                     "(transmissibility) | steady state | particle-steps | cost / reference "
                     "| wall_time_s |")
        lines.append("|---|---|---|---|---|---|---|---|---|")
        for j in by_sweep[name]:
            ref = ref_by_seed.get(j.seed)
            label = j.knob_against(ref)
            if not j.result:
                lines.append(f"| {label} | {j.seed} | not run | | | | | | |")
                continue
            err = abs(j.value("damping_effect_dB") - ref.value("damping_effect_dB")) if ref else None
            err_t = (abs(j.value("transmissibility_dB") - ref.value("transmissibility_dB"))
                     if ref else None)
            ratio = j.particle_steps / ref.particle_steps if ref else None
            lines.append(f"| {label} | {j.seed} | {fmt(j.value('damping_effect_dB'))} | "
                         f"{fmt(err)} | {fmt(err_t)} | "
                         f"{fmt(j.result['steady_state']['reached'])} | {j.particle_steps:.3g} | "
                         f"{fmt(ratio, 2)} | {fmt(j.wall_time_s, 1)} |")
            if err is not None:
                points.append((j.particle_steps, err, f"{knob}: {label}", j.particle_steps / ref.particle_steps))
        lines.append("")
    ref1 = ref_by_seed.get(1)
    if ref1:
        points.append((ref1.particle_steps, 0.0, REFERENCE_LABEL, 1.0))
    return {"scatter": scatter, "lines": lines}, points


# Sweeps whose jobs vary only what the planner sets (time step, duration) or may suggest
# (Young's modulus); packing, granule size and settle time change the bed or its making.
PLANNER_KNOBS = ("reference", "duration", "time-step", "time-step-fine", "combined",
                 "youngs-modulus")
REFERENCE_MODULUS_PA = 1.4e10


def setting_of(j):
    """(time step / automatic step, duration_s, Young's modulus factor) of a job. The step
    fraction is rounded to the nearest 0.05: the automatic step moves by about 1 % with
    frequency (the expected impact speed), so a step written as a number is 0.99-1.01 of it
    at another frequency; the setting is still "1 x auto"."""
    auto = 0.5 * j.result["stability_bound_s"]
    return (round(j.result["time_step_s"] / auto * 20) / 20, j.scene["numerics"]["duration_s"],
            round(j.scene["granules"]["youngs_modulus_Pa"] / REFERENCE_MODULUS_PA, 4))


def plan_table(by_sweep):
    """The planner's settings (engine/accuracy_table.cpp) from the measured jobs.

    A setting is (time step / automatic step, duration, Young's modulus factor); its error
    is the largest paired error over the scenes (frequencies) it was measured on, plus the
    230 Hz reference's seed-to-seed scatter: the promise is against the mean over packings,
    not against one packing. The automatic step is 0.5 x stability_bound_s for these scenes
    (the stability bound is what limits it: docs/numerics.md)."""
    scatter = seed_scatter(by_sweep)[0] or 0.0
    settings = {}
    for name, jobs in by_sweep.items():
        if not name.startswith("study-"):
            continue
        scene, _, knob = name[len("study-"):].partition("-")
        if knob not in PLANNER_KNOBS or (knob == "reference" and scene != "quick"):
            continue  # other frequencies' references compare with themselves
        refs = finest(by_sweep.get(f"study-{scene}-reference", []), lambda j: j.seed)
        for j in jobs:
            ref = refs.get(j.seed)
            if not j.result or not ref:
                continue
            key = setting_of(j)
            err = abs(j.value("damping_effect_dB") - ref.value("damping_effect_dB"))
            entry = settings.setdefault(key, {"errors": [], "scenes": set(), "pps": []})
            entry["errors"].append(err)
            entry["scenes"].add(scene)
    lines, promises = [], {}
    for (fraction, duration, factor), entry in sorted(settings.items(), key=lambda kv: (kv[0][2], -kv[0][0], kv[0][1])):
        label = f"dt {fraction:g} x auto, {duration:g} s" + ("" if factor == 1 else f", E x {factor:g}")
        promise = max(entry["errors"]) + scatter
        promises[(fraction, duration, factor)] = (label, promise)
        lines.append(f'      {{"{label}", {fraction:g}, {duration:g}, {factor:g}, {promise:.3f}, '
                     f'"{", ".join(sorted(entry["scenes"]))}"}},')
    return lines, scatter, promises


def held_out_table(by_sweep):
    """The planner's held-out check: each job of `study-heldout-planned` (numerics.accuracy_dB
    set: the planner chose its step and duration) against the job of `study-heldout-fine`
    with the same swept values (the study's reference settings)."""
    promises = plan_table(by_sweep)[2]
    planned = by_sweep.get("study-heldout-planned", [])
    swept = lambda j: tuple((p, v) for p, v in j.parameters if p in j.axes)
    fine = finest(by_sweep.get("study-heldout-fine", []), swept)
    if not planned:
        return []
    lines = ["### The planner's held-out check", "",
             "| scene (swept values) | setting chosen | promised dB | fine damping_effect_dB | "
             "planned damping_effect_dB | realised error dB | within | planned cost / fine |",
             "|---|---|---|---|---|---|---|---|"]
    within = done = 0
    for j in planned:
        f = fine.get(swept(j))
        label = j.knob
        if not j.result or not f or not f.result:
            lines.append(f"| {label} | | | | | not run | | |")
            continue
        # The promise of the setting the job ran, in the planner's table as this export
        # regenerates it (a job run before the table was last regenerated recorded the
        # promise of its day in result.json's accuracy_plan).
        setting, promised = promises.get(setting_of(j), ("not in the table", None))
        err = abs(j.value("damping_effect_dB") - f.value("damping_effect_dB"))
        ok = promised is not None and err <= promised
        within += ok
        done += 1
        lines.append(f"| {label} | {setting} | {fmt(promised)} | "
                     f"{fmt(f.value('damping_effect_dB'))} | {fmt(j.value('damping_effect_dB'))} | "
                     f"{fmt(err)} | {'yes' if ok else 'NO'} | "
                     f"{j.particle_steps / f.particle_steps:.2f} |")
    lines += ["", f"Within the promise: {within} of {done} scenes run ({len(planned)} in the check).", ""]
    return lines


def cost_model_rate():
    """The cost model's particle-steps per CPU second (engine/cost_model.cpp, measured by
    scripts/make_cost_model.sh), read from the source beside this script."""
    import re
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "engine", "cost_model.cpp")
    with open(path, encoding="utf-8") as f:
        return float(re.search(r"model\{\s*([0-9.eE+-]+)\s*,", f.read()).group(1))


def pareto(points):
    """Points no other point beats in both wall time and error."""
    front = []
    for p in sorted(points, key=lambda p: (p[0], p[1])):
        if not front or p[1] < front[-1][1]:
            front.append(p)
    return front


def svg_plot(points, scatter, title, relative=False):
    """points: (particle-steps, error, label, cost relative to the reference). relative: the
    x axis is the cost relative to each point's own reference (several scenes in one plot)."""
    points = [((p[3] if relative else p[0]),) + tuple(p[1:3]) for p in points]
    W, H, L, R, T, B = 760, 460, 70, 20, 40, 50
    xs = [p[0] for p in points]
    ys = [p[1] for p in points]
    xlo, xhi = math.log10(min(xs)) - 0.1, math.log10(max(xs)) + 0.1
    yhi = max(ys + [scatter or 0]) * 1.1 or 1
    X = lambda v: L + (math.log10(v) - xlo) / (xhi - xlo) * (W - L - R)
    Y = lambda v: T + (1 - v / yhi) * (H - T - B)
    s = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
         f'font-family="sans-serif" font-size="11">',
         f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="13">{title}</text>',
         f'<rect x="{L}" y="{T}" width="{W - L - R}" height="{H - T - B}" fill="none" stroke="#444"/>']
    decade = math.floor(xlo)
    while decade <= xhi:
        for m in (1, 2, 5):
            v = m * 10 ** decade
            if xlo <= math.log10(v) <= xhi:
                s.append(f'<line x1="{X(v):.1f}" y1="{H - B}" x2="{X(v):.1f}" y2="{H - B + 4}" stroke="#444"/>')
                s.append(f'<text x="{X(v):.1f}" y="{H - B + 16}" text-anchor="middle">{v:g}</text>')
        decade += 1
    step = 10 ** math.floor(math.log10(yhi / 4))
    for m in (1, 2, 5, 10):
        if yhi / (m * step) <= 6:
            step *= m
            break
    v = 0.0
    while v <= yhi:
        s.append(f'<line x1="{L - 4}" y1="{Y(v):.1f}" x2="{L}" y2="{Y(v):.1f}" stroke="#444"/>')
        s.append(f'<text x="{L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end">{v:g}</text>')
        v += step
    xlabel = ("cost: particle-steps relative to the scene's reference (log)" if relative else
              f"cost: particle-steps of settling and excitation (log; CPU s = particle-steps / {cost_model_rate():.3g}, engine/cost_model.cpp)")
    s.append(f'<text x="{(L + W - R) / 2}" y="{H - 12}" text-anchor="middle">{xlabel}</text>')
    s.append(f'<text x="16" y="{(T + H - B) / 2}" text-anchor="middle" '
             f'transform="rotate(-90 16 {(T + H - B) / 2})">|error| of damping_effect_dB vs reference (dB)</text>')
    if scatter:
        s.append(f'<line x1="{L}" y1="{Y(scatter):.1f}" x2="{W - R}" y2="{Y(scatter):.1f}" '
                 f'stroke="#888" stroke-dasharray="5,4"/>')
        s.append(f'<text x="{W - R - 4}" y="{Y(scatter) - 4:.1f}" text-anchor="end" fill="#666">'
                 f'seed-to-seed scatter of the reference ({scatter:.3f} dB)</text>')
    front = pareto(points)
    s.append('<polyline fill="none" stroke="#c33" stroke-width="1.5" points="' +
             " ".join(f"{X(p[0]):.1f},{Y(p[1]):.1f}" for p in front) + '"/>')
    for p in points:
        on = p in front
        s.append(f'<circle cx="{X(p[0]):.1f}" cy="{Y(p[1]):.1f}" r="4" '
                 f'fill="{"#c33" if on else "#36c"}" stroke="none"/>')
        # A label near the right edge ends at its point instead of starting there.
        right = X(p[0]) > W - R - 160
        s.append(f'<text x="{X(p[0]) + (-6 if right else 6):.1f}" y="{Y(p[1]) - 5:.1f}" '
                 f'text-anchor="{"end" if right else "start"}" fill="#333">{p[2]}</text>')
    s.append(f'<text x="{L + 6}" y="{T + 14}" fill="#c33">red: the Pareto front (nothing both faster and more accurate)</text>')
    s.append("</svg>")
    return "\n".join(s) + "\n"


def replace_block(path, begin, end, text):
    """Rewrite the part of the markdown file `path` between the marker lines `begin` and
    `end` with `text`, keeping the rest byte for byte (--doc here and in scripts/paper_figures.py).
    A block whose begin marker is indented (a table inside a list item) gets that
    indentation on every non-empty line of `text` and before its end marker."""
    with open(path, encoding="utf-8") as f:
        doc = f.read()
    if begin not in doc or end not in doc:
        sys.exit(f"{path}: no '{begin}' ... '{end}' markers")
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    indent = head[head.rfind("\n") + 1:]
    if indent.strip():
        indent = ""  # the marker follows other text on its line: nothing to carry over
    text = "".join(f"{indent}{line}" if line.strip() else line for line in text.splitlines(keepends=True))
    with open(path, "w", encoding="utf-8") as f:
        f.write(head + begin + "\n" + text + indent + end + tail)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("exports", nargs="+")
    parser.add_argument("--scene", action="append", help="scene name(s) of the study (default: all)")
    parser.add_argument("--markdown", help="write the tables here (default: standard output)")
    parser.add_argument("--svg", help="write the error-vs-wall-time plot of the first scene here")
    parser.add_argument("--doc", help="write the tables into this markdown file, between the "
                        "lines <!-- BLOCK --> and <!-- /BLOCK --> (--block), leaving the rest")
    parser.add_argument("--block", default="paper-knobs", help="the block --doc replaces "
                        "(default paper-knobs, docs/accuracy.md)")
    parser.add_argument("--svg-combined", help="write one plot of every scene's knobs here, the "
                        "cost relative to each scene's own reference (the paper scene's masses)")
    parser.add_argument("--plan-table", action="store_true",
                        help="print the planner's table (engine/accuracy_table.cpp) instead")
    args = parser.parse_args()
    by_sweep = load(args.exports)
    if args.plan_table:
        lines, scatter, _ = plan_table(by_sweep)
        print(f"// seed-to-seed scatter of the reference: {scatter:.3f} dB (added to every error)")
        print("\n".join(lines))
        return
    scenes = args.scene or sorted({n.split("-")[1] for n in by_sweep
                                   if n.startswith("study-") and not n.startswith("study-heldout-")})
    out, plotted, combined = [], False, []
    for scene in scenes:
        tables, points = study_tables(by_sweep, scene)
        if tables is None:
            out.append(f"### Scene `{scene}`: no reference results yet\n")
            continue
        out.extend(tables["lines"])
        if args.svg and not plotted and len(points) > 1:
            with open(args.svg, "w", encoding="utf-8") as f:
                f.write(svg_plot(points, tables["scatter"], f"Error of the damping effect vs cost, scene {scene}"))
            plotted = True
        combined += [(p[0], p[1], f"{scene} {p[2]}", p[3]) for p in points if p[2] != REFERENCE_LABEL]
    if args.svg_combined and combined:
        combined.append((None, 0.0, "the references", 1.0))  # every reference, drawn once at 1
        with open(args.svg_combined, "w", encoding="utf-8") as f:
            f.write(svg_plot(combined, None, "Error of the damping effect vs relative cost, scenes "
                             + ", ".join(scenes), relative=True))
    out.extend(held_out_table(by_sweep))
    text = "\n".join(out) + "\n"
    if args.doc:
        # The tables one heading level down, as a section of the page.
        block = text.rstrip("\n").replace("### Scene", "#### Scene").replace("\n#### Knob", "\n##### Knob")
        replace_block(args.doc, f"<!-- {args.block} -->", f"<!-- /{args.block} -->",
                                    "\n" + block + "\n\n")
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
