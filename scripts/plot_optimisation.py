#!/usr/bin/env python3
"""Convergence plot of an optimisation, as SVG, from `granudamp optimise --format json`.

    build/app/granudamp optimise OPT.json --format json > run.json
    scripts/plot_optimisation.py run.json docs/optimise-quick.svg

Left: the objective of every evaluation (filled: feasible, hollow red: infeasible or
failed), the best so far as a step line, the base scene as a dashed line. Right, for two
design variables: the evaluated designs in the plane of the two, numbered in order (where the
numbers would not overlap), the best one circled. Plain SVG, no plotting library.
"""
import json
import math
import sys


def ticks(lo, hi, count=5):
    """Round tick values covering [lo, hi]."""
    if hi <= lo:
        hi = lo + 1
    raw = (hi - lo) / count
    step = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        if raw <= m * step:
            step *= m
            break
    first = math.ceil(lo / step) * step
    out = []
    v = first
    while v <= hi + 1e-9 * step:
        out.append(round(v, 10))
        v += step
    return out


class Panel:
    def __init__(self, x0, y0, w, h, xlo, xhi, ylo, yhi):
        self.x0, self.y0, self.w, self.h = x0, y0, w, h
        pad_x = (xhi - xlo) * 0.05 or 0.5
        pad_y = (yhi - ylo) * 0.08 or 0.5
        self.xlo, self.xhi = xlo - pad_x, xhi + pad_x
        self.ylo, self.yhi = ylo - pad_y, yhi + pad_y

    def x(self, v):
        return self.x0 + (v - self.xlo) / (self.xhi - self.xlo) * self.w

    def y(self, v):
        return self.y0 + self.h - (v - self.ylo) / (self.yhi - self.ylo) * self.h

    def axes(self, xlabel, ylabel):
        s = [f'<rect x="{self.x0}" y="{self.y0}" width="{self.w}" height="{self.h}" '
             f'fill="none" stroke="#444"/>']
        for t in ticks(self.xlo, self.xhi):
            X = self.x(t)
            s.append(f'<line x1="{X:.1f}" y1="{self.y0 + self.h}" x2="{X:.1f}" '
                     f'y2="{self.y0 + self.h + 4}" stroke="#444"/>')
            s.append(f'<text x="{X:.1f}" y="{self.y0 + self.h + 16}" text-anchor="middle">'
                     f'{t:g}</text>')
        for t in ticks(self.ylo, self.yhi):
            Y = self.y(t)
            s.append(f'<line x1="{self.x0 - 4}" y1="{Y:.1f}" x2="{self.x0}" y2="{Y:.1f}" '
                     f'stroke="#444"/>')
            s.append(f'<text x="{self.x0 - 6}" y="{Y + 4:.1f}" text-anchor="end">{t:g}</text>')
        s.append(f'<text x="{self.x0 + self.w / 2}" y="{self.y0 + self.h + 34}" '
                 f'text-anchor="middle">{xlabel}</text>')
        s.append(f'<text transform="translate({self.x0 - 48},{self.y0 + self.h / 2}) rotate(-90)" '
                 f'text-anchor="middle">{ylabel}</text>')
        return s


def main(source, target):
    with open(source) as f:
        doc = json.load(f)
    history = doc["history"]
    quantity = doc["quantity"]
    values = [r["objective"] for r in history if r["objective"] is not None]
    base = doc["base"]["objective"] if doc.get("base") and doc["base"].get("objective") is not None else None
    lo = min(values + ([base] if base is not None else []))
    hi = max(values + ([base] if base is not None else []))
    if "variables" in doc:
        paths = [v["path"] for v in doc["variables"]]  # the description's order
    else:
        paths = list(history[0]["design"].keys()) if history else []
    two = len(paths) == 2
    width = 960 if two else 520
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="380" '
           f'font-family="sans-serif" font-size="12">',
           '<rect width="100%" height="100%" fill="white"/>',
           f'<text x="20" y="22" font-size="14">{doc["name"]}: {doc["goal"]} {quantity} '
           f'({doc["algorithm"]}, {doc["evaluations"]} evaluations)</text>']
    p = Panel(80, 50, 400, 260, 1, max(2, len(history)), lo, hi)
    svg += p.axes("evaluation", quantity)
    if base is not None:
        svg.append(f'<line x1="{p.x0}" y1="{p.y(base):.1f}" x2="{p.x0 + p.w}" y2="{p.y(base):.1f}" '
                   f'stroke="#888" stroke-dasharray="5,4"/>')
        svg.append(f'<text x="{p.x0 + p.w - 4}" y="{p.y(base) - 5:.1f}" text-anchor="end" '
                   f'fill="#666">base scene {base:.3g}</text>')
    steps, last_y = [], None
    for r in history:
        if r["best_so_far"] is None:
            continue
        X, Y = p.x(r["evaluation"]), p.y(r["best_so_far"])
        steps.append(f"{X:.1f},{(Y if last_y is None else last_y):.1f} {X:.1f},{Y:.1f}")
        last_y = Y
    if steps:
        svg.append(f'<polyline points="{" ".join(steps)}" fill="none" stroke="#1f77b4" '
                   f'stroke-width="2"/>')
    for r in history:
        if r["objective"] is None:
            continue
        X, Y = p.x(r["evaluation"]), p.y(r["objective"])
        if r["feasible"]:
            svg.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="4" fill="#1f77b4"/>')
        else:
            svg.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="4" fill="none" stroke="#d62728"/>')
    svg.append(f'<text x="{p.x0 + 6}" y="{p.y0 + 16}" fill="#1f77b4">line: best so far</text>')
    if two:
        xs = [r["design"][paths[0]] for r in history]
        ys = [r["design"][paths[1]] for r in history]
        q = Panel(580, 50, 340, 260, min(xs), max(xs), min(ys), max(ys))
        svg += q.axes(paths[0], paths[1])
        best = doc["best"]["evaluation"] if doc.get("best") else None
        labelled = []  # label positions so far: a label that would overlap one is left out
        for r, X0, Y0 in zip(history, xs, ys):
            X, Y = q.x(X0), q.y(Y0)
            colour = "#1f77b4" if r["feasible"] else "#d62728"
            svg.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="3" fill="{colour}"/>')
            if all(abs(X - a) > 14 or abs(Y - b) > 10 for a, b in labelled):
                svg.append(f'<text x="{X + 5:.1f}" y="{Y - 4:.1f}" font-size="10">'
                           f'{r["evaluation"]}</text>')
                labelled.append((X, Y))
            if r["evaluation"] == best:
                svg.append(f'<circle cx="{X:.1f}" cy="{Y:.1f}" r="8" fill="none" stroke="black"/>')
        svg.append(f'<text x="{q.x0}" y="{q.y0 - 8}">designs in order (circled: the best)</text>')
    svg.append("</svg>")
    with open(target, "w") as f:
        f.write("\n".join(svg) + "\n")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: plot_optimisation.py RUN.json OUT.svg")
    main(sys.argv[1], sys.argv[2])
