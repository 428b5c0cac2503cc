#!/usr/bin/env python3
"""Every CSV of an output folder, timing aside, against a manifest or another folder.

A change that is meant to leave dsgrid's results alone (a redesign, a speed-up) must leave
every number of `dsgrid reproduce` as it was, to the last digit. This script reads every
CSV under an output folder, drops what measures time rather than results (columns named
`*_ms*`, `item_s*`, `wall_s`, `cpu_s`, `real_time_factor`; the `timing` experiment's folder and `cost.csv`
whole) and hashes the rest, row by row, in file order.

    check_outputs.py hash OUT > MANIFEST       one `sha256  path` line per CSV
    check_outputs.py verify OUT MANIFEST       exit 1 naming every CSV that differs
    check_outputs.py compare A B               exit 1 naming the first differing row per CSV

The manifest of `dsgrid reproduce --quick` is `tests/data/reproduce_quick.sha256`; CI
verifies a fresh run against it. Rewrite it (`hash`) only with a change that is meant to
move the numbers, and say so in the commit.
"""
import hashlib
import re
import sys
from pathlib import Path

TIMING = re.compile(r"(_ms($|_))|(^item_s($|_))|(^(wall|cpu)_s$)|(^real_time_factor$)")
SKIPPED_DIRS = {"timing"}
SKIPPED_FILES = {"cost.csv"}


def csvs(root: Path):
    for p in sorted(root.rglob("*.csv")):
        rel = p.relative_to(root)
        if rel.parts[0] in SKIPPED_DIRS or rel.name in SKIPPED_FILES:
            continue
        yield rel


def rows(path: Path):
    """The file's lines with timing columns dropped (comment lines kept as they are)."""
    keep = None
    for line in path.read_text().splitlines():
        if line.startswith("#"):
            yield line
            continue
        cells = line.split(",")
        if keep is None:
            keep = [i for i, name in enumerate(cells) if not TIMING.search(name)]
        yield ",".join(cells[i] for i in keep if i < len(cells))


def digest(path: Path) -> str:
    h = hashlib.sha256()
    for r in rows(path):
        h.update(r.encode())
        h.update(b"\n")
    return h.hexdigest()


def manifest(root: Path) -> dict:
    return {str(rel): digest(root / rel) for rel in csvs(root)}


def main() -> int:
    if len(sys.argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    verb, root = sys.argv[1], Path(sys.argv[2])
    if not root.is_dir():
        print(f"{root}: not a folder", file=sys.stderr)
        return 2
    if verb == "hash":
        for rel, h in manifest(root).items():
            print(f"{h}  {rel}")
        return 0
    if verb == "verify" and len(sys.argv) == 4:
        want = {}
        for line in Path(sys.argv[3]).read_text().splitlines():
            h, rel = line.split("  ", 1)
            want[rel] = h
        got = manifest(root)
        bad = [f"{rel}: differs" for rel in want if rel in got and got[rel] != want[rel]]
        bad += [f"{rel}: missing" for rel in want if rel not in got]
        bad += [f"{rel}: not in the manifest" for rel in got if rel not in want]
        for b in bad:
            print(b, file=sys.stderr)
        print(f"{len(want)} CSVs, {len(bad)} differ")
        return 1 if bad else 0
    if verb == "compare" and len(sys.argv) == 4:
        other = Path(sys.argv[3])
        a, b = set(map(str, csvs(root))), set(map(str, csvs(other)))
        bad = 0
        for rel in sorted(a | b):
            if rel not in a or rel not in b:
                print(f"{rel}: only in {'the second' if rel in b else 'the first'}")
                bad += 1
                continue
            ra, rb = list(rows(root / rel)), list(rows(other / rel))
            if ra != rb:
                bad += 1
                k = next((i for i, (x, y) in enumerate(zip(ra, rb)) if x != y), min(len(ra), len(rb)))
                print(f"{rel}: row {k + 1} differs:\n  {ra[k] if k < len(ra) else '(none)'}\n  {rb[k] if k < len(rb) else '(none)'}")
        print(f"{len(a | b)} CSVs, {bad} differ")
        return 1 if bad else 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
