#!/usr/bin/env python3
"""The run-to-run spread of the report's single-run claims.

A claim decided on one run (`seeds` = 1 in claims.csv) has a fixed margin; that margin is
honest only where the effect's spread over seeds is far below its distance from the margin.
This runs `dsgrid reproduce --only IDS --seed-offset K` for K = 0 … N−1 (every bundled
scenario's seed + K: other sensor noise and scene relief), reads each run's claims.csv and
writes, per single-run effect, its values over the seeds, their mean and standard deviation,
and how many standard deviations the nearest margin (±margin) is from the mean:

    scripts/seed_spread.py target/release/dsgrid OUT [--seeds 5] [--only roll_turn,...]
        > tests/data/seed_spread.csv

The bundled table (tests/data/seed_spread.csv) is what the claims quote and what
`crates/eval/src/experiments/seed_spread.rs`'s test holds the margins to.
"""

import argparse
import csv
import io
import math
import os
import subprocess
import sys

SINGLE_RUN = "roll_turn,pose_error,moving_box,urban_static"


def run(dsgrid, out, k, only):
    folder = os.path.join(out, f"seed_{k}")
    if not os.path.exists(os.path.join(folder, "claims.csv")):
        subprocess.run(
            [dsgrid, "reproduce", "--only", only, "--seed-offset", str(k), "--out", folder, "--force"],
            check=True,
            stdout=subprocess.DEVNULL,
        )
    with open(os.path.join(folder, "claims.csv"), newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dsgrid")
    ap.add_argument("out")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--only", default=SINGLE_RUN)
    a = ap.parse_args()
    if a.seeds < 2:
        sys.exit("--seeds: at least 2 (a spread needs two runs)")
    values = {}
    for k in range(a.seeds):
        for r in run(a.dsgrid, a.out, k, a.only):
            if r["seeds"] != "1" or not r["effect"]:
                continue
            key = (r["experiment"], r["claim"], r["part"])
            values.setdefault(key, {"margin": float(r["margin"]), "v": [], "verdicts": []})
            values[key]["v"].append(float(r["effect"]))
            values[key]["verdicts"].append(r["part_verdict"])
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["experiment", "claim", "part", "seeds", "margin", "mean", "std", "min", "max",
                "margin_distance_std", "verdicts"])
    for (exp, claim, part), d in values.items():
        v = d["v"]
        n = len(v)
        mean = sum(v) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in v) / (n - 1)) if n > 1 else 0.0
        m = d["margin"]
        distance = min(abs(mean - m), abs(mean + m))
        sigmas = distance / std if std > 0 else math.inf
        w.writerow([exp, claim, part, n, f"{m:.6g}", f"{mean:.6g}", f"{std:.6g}", f"{min(v):.6g}",
                    f"{max(v):.6g}", "inf" if math.isinf(sigmas) else f"{sigmas:.3g}",
                    ";".join(sorted(set(d["verdicts"])))])


if __name__ == "__main__":
    main()
