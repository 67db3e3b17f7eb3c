#!/usr/bin/env python3
"""Differential test data for crates/afrl-fuzzy: random engines evaluated by pyfuzzylite 8.

Writes, into OUT_DIR, `rand<seed>_<k>.fll` (a random engine in the FuzzyLite Language) and
`rand<seed>_<k>.fld` (a header of variable names, then one row per evaluation: the inputs and
the outputs that pyfuzzylite computed, numbers in their shortest exact form). Rows are evaluated
one after another on one engine, as `afrl fuzzy eval --fld` does, so lock-previous carries over.

The engines cover every term type, hedge, norm, activation method and defuzzifier that both
pyfuzzylite 8 and afrl know; Mamdani, Takagi-Sugeno and Tsukamoto outputs; inputs inside and
outside the input ranges. Engines that pyfuzzylite refuses to load or evaluate are skipped and
counted on stderr (none are expected).

    python3 tools/fuzzy_differential.py --seed 1 --count 300 --rows 30 OUT_DIR

Used by crates/afrl-fuzzy/tests/differential.rs (which compares afrl with these outputs) and to
regenerate the committed fixtures in crates/afrl-fuzzy/tests/fixtures/differential/.
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from pathlib import Path

TNORMS = [
    "Minimum", "AlgebraicProduct", "BoundedDifference", "DrasticProduct", "EinsteinProduct",
    "HamacherProduct", "NilpotentMinimum",
]
SNORMS = [
    "Maximum", "AlgebraicSum", "BoundedSum", "NormalizedSum", "DrasticSum", "EinsteinSum",
    "HamacherSum", "NilpotentMaximum", "UnboundedSum",
]
HEDGES = ["not", "very", "somewhat", "extremely", "seldom"]
INTEGRAL = ["Centroid", "Bisector", "SmallestOfMaximum", "LargestOfMaximum", "MeanOfMaximum"]
# Terms of x alone; monotonic ones also serve Tsukamoto outputs.
SHAPES = [
    "Triangle", "Trapezoid", "Rectangle", "Discrete", "Bell", "Cosine", "Gaussian",
    "GaussianProduct", "PiShape", "SigmoidDifference", "SigmoidProduct", "Spike", "Concave",
    "Ramp", "Sigmoid", "SShape", "ZShape", "Binary", "Arc", "SemiEllipse",
]
MONOTONIC = ["Concave", "Ramp", "Sigmoid", "SShape", "ZShape", "Arc"]


def num(x: float) -> str:
    """Shortest text that reads back to the same float (FLL and FLD spelling of nan/inf)."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


class Gen:
    def __init__(self, rng: random.Random) -> None:
        self.r = rng

    def u(self, lo: float, hi: float) -> float:
        return round(self.r.uniform(lo, hi), 3)

    def sorted_points(self, lo: float, hi: float, n: int) -> list[float]:
        pts = sorted(self.u(lo, hi) for _ in range(n))
        # Distinct, increasing vertices: the shapes every fuzzylite documents.
        for i in range(1, n):
            if pts[i] <= pts[i - 1]:
                pts[i] = round(pts[i - 1] + 0.001 * (1 + self.r.randrange(5)), 3)
        return pts

    def shape(self, kind: str, lo: float, hi: float) -> str:
        w = hi - lo
        a, b = lo - 0.1 * w, hi + 0.1 * w
        u, r = self.u, self.r
        if kind == "Triangle":
            p = self.sorted_points(a, b, 3)
        elif kind in ("Trapezoid", "PiShape"):
            p = self.sorted_points(a, b, 4)
        elif kind == "Rectangle":
            p = self.sorted_points(a, b, 2)
        elif kind == "Discrete":
            xs = self.sorted_points(a, b, r.randrange(2, 6))
            p = [v for x in xs for v in (x, round(r.random(), 3))]
        elif kind == "Bell":
            p = [u(a, b), u(0.05 * w, 0.5 * w), u(0.5, 4.0)]
        elif kind in ("Cosine", "Spike"):
            p = [u(a, b), u(0.05 * w, 0.8 * w)]
        elif kind == "Gaussian":
            p = [u(a, b), u(0.02 * w, 0.4 * w)]
        elif kind == "GaussianProduct":
            m1, m2 = self.sorted_points(a, b, 2)
            p = [m1, u(0.02 * w, 0.3 * w), m2, u(0.02 * w, 0.3 * w)]
        elif kind in ("SigmoidDifference", "SigmoidProduct"):
            left, right = self.sorted_points(a, b, 2)
            s = 10.0 / w
            falling = u(2 * s, 12 * s) if kind == "SigmoidDifference" else -u(2 * s, 12 * s)
            p = [left, u(2 * s, 12 * s), falling, right]
        elif kind == "Sigmoid":
            s = 10.0 / w
            p = [u(a, b), r.choice([1, -1]) * u(2 * s, 20 * s)]
        elif kind in ("Ramp", "SShape", "ZShape", "Arc", "Concave"):
            p = self.sorted_points(a, b, 2)
            if kind in ("Ramp", "Arc", "Concave") and r.random() < 0.5:
                p.reverse()
        elif kind == "SemiEllipse":
            p = self.sorted_points(a, b, 2)
        elif kind == "Binary":
            p = [u(a, b), r.choice([math.inf, -math.inf])]
        else:
            raise ValueError(kind)
        text = f"{kind} " + " ".join(num(v) for v in p)
        if r.random() < 0.2:
            text += " " + num(u(0.3, 1.0))
        return text

    def engine(self, name: str) -> tuple[str, list[tuple[float, float]]]:
        r, u = self.r, self.u
        lines = [f"Engine: {name}"]
        n_in = r.randrange(1, 4)
        inputs: list[tuple[str, float, float, list[str]]] = []
        for i in range(n_in):
            lo = u(-5, 3)
            hi = round(lo + u(0.5, 6), 3)
            terms = [f"t{k}" for k in range(r.randrange(2, 5))]
            lines += [f"InputVariable: in{i}", "  enabled: true", f"  range: {num(lo)} {num(hi)}",
                      f"  lock-range: {'true' if r.random() < 0.2 else 'false'}"]
            for t in terms:
                lines.append(f"  term: {t} {self.shape(r.choice(SHAPES), lo, hi)}")
            inputs.append((f"in{i}", lo, hi, terms))
        kind = r.choice(["mamdani", "mamdani", "takagi-sugeno", "tsukamoto"])
        outputs: list[tuple[str, list[str]]] = []
        for o in range(r.randrange(1, 3)):
            lo = u(-3, 2)
            hi = round(lo + u(1, 6), 3)
            terms = [f"o{k}" for k in range(r.randrange(2, 5))]
            if kind == "mamdani":
                aggregation = r.choice(SNORMS)
                resolution = r.choice(["", " 50", " 100", " 200", " 500"])
                defuzzifier = r.choice(INTEGRAL) + resolution
                shapes = [self.shape(r.choice(SHAPES), lo, hi) for _ in terms]
            elif kind == "takagi-sugeno":
                aggregation = r.choice(["none", "none"] + SNORMS)
                defuzzifier = r.choice(["WeightedAverage", "WeightedSum"]) + r.choice(["", " TakagiSugeno"])
                shapes = []
                for _ in terms:
                    c = r.random()
                    if c < 0.4:
                        shapes.append(f"Constant {num(u(lo, hi))}")
                    elif c < 0.8:
                        k = n_in + r.randrange(2)
                        shapes.append("Linear " + " ".join(num(u(-2, 2)) for _ in range(k)))
                    else:
                        # pyfuzzylite's function parser has no unary minus: only positive numbers.
                        v = r.choice(inputs)[0]
                        shapes.append(r.choice([
                            f"Function {num(u(0, 2))} * {v} {r.choice('+-')} {num(u(0, 1))}",
                            f"Function sin({v}) + {num(u(0, 1))}",
                            f"Function {v} * {v} - {num(u(0, 2))}",
                        ]))
            else:
                aggregation = r.choice(["none", "none"] + SNORMS)
                defuzzifier = r.choice(["WeightedAverage", "WeightedSum"]) + r.choice(["", " Tsukamoto"])
                shapes = [self.shape(r.choice(MONOTONIC), lo, hi) for _ in terms]
            default = r.choice(["nan", "nan", num(u(lo, hi))])
            lines += [f"OutputVariable: out{o}", "  enabled: true", f"  range: {num(lo)} {num(hi)}",
                      f"  lock-range: {'true' if r.random() < 0.3 else 'false'}",
                      f"  aggregation: {aggregation}", f"  defuzzifier: {defuzzifier}",
                      f"  default: {default}",
                      f"  lock-previous: {'true' if r.random() < 0.2 else 'false'}"]
            for t, s in zip(terms, shapes):
                lines.append(f"  term: {t} {s}")
            outputs.append((f"out{o}", terms))
        for b in range(1 if r.random() < 0.8 else 2):
            self.block(lines, b, kind, inputs, outputs)
        return "\n".join(lines) + "\n", [(lo, hi) for _, lo, hi, _ in inputs]

    def block(self, lines: list[str], b: int, kind: str, inputs: list, outputs: list) -> None:
        r, u = self.r, self.u
        activation = r.choice([
            "General", "General", "General", "Proportional",
            f"First {r.randrange(1, 4)} {num(u(0, 0.6))}", f"Last {r.randrange(1, 4)} {num(u(0, 0.6))}",
            f"Highest {r.randrange(1, 4)}", f"Lowest {r.randrange(1, 4)}",
            f"Threshold {r.choice(['<', '<=', '==', '!=', '>=', '>'])} {num(u(0, 0.6))}",
        ])
        implication = r.choice(TNORMS) if kind == "mamdani" or r.random() < 0.5 else "none"
        lines += [f"RuleBlock: rules{b}", "  enabled: true", f"  conjunction: {r.choice(TNORMS)}",
                  f"  disjunction: {r.choice(SNORMS)}", f"  implication: {implication}",
                  f"  activation: {activation}"]
        # Sometimes an antecedent reads the first output (chaining): its activation so far.
        chain = len(outputs) > 1 and r.random() < 0.3
        for _ in range(r.randrange(2, 8)):
            props = []
            for _ in range(r.randrange(1, 4)):
                if chain and r.random() < 0.3:
                    v, terms = outputs[0]
                else:
                    v, _, _, terms = r.choice(inputs)
                hedges = [r.choice(HEDGES) for _ in range(r.choice([0, 0, 0, 1, 1, 2]))]
                if r.random() < 0.05:
                    props.append(f"{v} is " + " ".join(hedges + ["any"]))
                else:
                    props.append(f"{v} is " + " ".join(hedges + [r.choice(terms)]))
            antecedent = props[0]
            for p in props[1:]:
                antecedent += f" {r.choice(['and', 'or'])} {p}"
            conclusions = []
            for v, terms in outputs:
                if len(outputs) > 1 and r.random() < 0.3:
                    continue
                hedges = [r.choice(HEDGES) for _ in range(r.choice([0, 0, 0, 0, 1]))]
                conclusions.append(f"{v} is " + " ".join(hedges + [r.choice(terms)]))
            if not conclusions:
                v, terms = outputs[0]
                conclusions.append(f"{v} is {r.choice(terms)}")
            rule = f"  rule: if {antecedent} then {' and '.join(conclusions)}"
            if r.random() < 0.2:
                rule += f" with {num(u(0.1, 1.0))}"
            lines.append(rule)

    def rows(self, ranges: list[tuple[float, float]], n: int) -> list[list[float]]:
        rows = []
        for _ in range(n):
            row = []
            for lo, hi in ranges:
                w = hi - lo
                c = self.r.random()
                if c < 0.75:
                    row.append(round(self.r.uniform(lo, hi), 9))
                elif c < 0.95:  # outside the range
                    row.append(round(self.r.choice([self.r.uniform(lo - w, lo), self.r.uniform(hi, hi + w)]), 9))
                else:
                    row.append(self.r.choice([lo, hi]))
            rows.append(row)
        return rows


def evaluate(fll: str, rows: list[list[float]]) -> list[list[float]]:
    import numpy as np
    import fuzzylite as fl

    engine = fl.FllImporter().from_string(fll)
    out = []
    for row in rows:
        for v, x in zip(engine.input_variables, row):
            v.value = x
        engine.process()
        out.append([float(np.take(v.value, -1)) for v in engine.output_variables])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out_dir", type=Path)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--count", type=int, default=300)
    ap.add_argument("--rows", type=int, default=30)
    a = ap.parse_args()
    import warnings

    import fuzzylite as fl

    warnings.simplefilter("ignore")
    if not fl.__version__.startswith("8."):
        print(f"expected pyfuzzylite 8, found {fl.__version__}", file=sys.stderr)
        return 2
    a.out_dir.mkdir(parents=True, exist_ok=True)
    gen = Gen(random.Random(a.seed))
    written, skipped = 0, 0
    for k in range(a.count):
        name = f"rand{a.seed}_{k}"
        fll, ranges = gen.engine(name)
        rows = gen.rows(ranges, a.rows)
        try:
            outputs = evaluate(fll, rows)
        except Exception as e:  # noqa: BLE001 - count and go on
            skipped += 1
            print(f"{name}: pyfuzzylite failed: {type(e).__name__}: {e}", file=sys.stderr)
            continue
        (a.out_dir / f"{name}.fll").write_text(fll)
        n_in, n_out = len(ranges), len(outputs[0])
        header = " ".join([f"in{i}" for i in range(n_in)] + [f"out{o}" for o in range(n_out)])
        body = "\n".join(" ".join(num(v) for v in row + out) for row, out in zip(rows, outputs))
        (a.out_dir / f"{name}.fld").write_text(header + "\n" + body + "\n")
        written += 1
    print(f"pyfuzzylite {fl.__version__}: wrote {written} engines to {a.out_dir}, skipped {skipped}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
