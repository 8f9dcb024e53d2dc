#!/usr/bin/env python3
"""Maps merged in range against one team map (`[knowledge] comm`), on generated floors.

For every family, seed and team size it generates the exploring scenario (`rescue-sim generate
KIND --explore`), runs it with `comm = "shared"` and with `comm = "range"` at each range, and
prints a markdown table: successes, contacts, and the makespan with range maps over the one
with one team map (median per range). Uses the release binary; runs missions one at a time.

    python3 scripts/explore_range_study.py [--bin target/release/rescue-sim] [--seeds 21 22]
"""

import argparse
import json
import statistics
import subprocess
import tempfile
from pathlib import Path

FAMILIES = ["rooms", "warehouse", "corridor", "crowd"]
ROBOTS = [2, 4, 8]
RANGES = [6.0, 15.0]


def run(binary: str, scenario: Path) -> dict:
    out = subprocess.run(
        [binary, "run", str(scenario), "--json"],
        check=False,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out[out.index("{") : out.rindex("}") + 1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="target/release/rescue-sim")
    ap.add_argument("--seeds", type=int, nargs="+", default=[21, 22])
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in FAMILIES:
            for seed in args.seeds:
                for n in ROBOTS:
                    out = Path(tmp) / f"{kind}-{seed}-{n}"
                    subprocess.run(
                        [args.bin, "generate", kind, "--seed", str(seed), "--robots",
                         str(n), "--explore", "--out", str(out)],
                        check=True,
                        capture_output=True,
                    )
                    scn = next(out.glob("*.toml"))
                    base = scn.read_text()
                    shared = run(args.bin, scn)
                    for r in RANGES:
                        scn.write_text(base + f'comm = "range"\ncomm_range_m = {r}\n')
                        rows.append((kind, seed, n, r, shared, run(args.bin, scn)))
                        scn.write_text(base)
    print("| comm_range_m | missions | all out (range / shared) | robot contacts | wall contacts | makespan range / shared, median | min | max |")
    print("|---|---|---|---|---|---|---|---|")
    for r in RANGES:
        sel = [x for x in rows if x[3] == r]
        ok = [x for x in sel if x[4]["success"] and x[5]["success"]]
        ratio = [x[5]["sim_time_s"] / x[4]["sim_time_s"] for x in ok]
        contacts = sum(x[5]["robot_contacts"] for x in sel)
        walls = sum(sum(rb["wall_contacts"] for rb in x[5]["robots"]) for x in sel)
        print(
            f"| {r:g} | {len(sel)} | {sum(x[5]['success'] for x in sel)} / "
            f"{sum(x[4]['success'] for x in sel)} | {contacts} | {walls} | "
            f"{statistics.median(ratio):.2f} | {min(ratio):.2f} | {max(ratio):.2f} |"
        )
    for x in rows:
        if not x[5]["success"]:
            print(f"- {x[0]} seed {x[1]} n={x[2]} range {x[3]:g}: {x[5]['failure']}")


if __name__ == "__main__":
    main()
