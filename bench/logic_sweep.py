#!/usr/bin/env python3
"""A quick sweep of navrl-logic over the benchmark families (n = 1..10), beside Lydia's figures.

For each family of shared/reference/ltlf/README.md and each n, runs the crate's `one` example
(`--repeat R`: R compilations of the minimal DFA, the median and the fastest printed) and prints
a markdown table with Lydia's time from that README (measured there, at another time, on the
same kind of 2-core machine, rounded to the millisecond: `0` means under 0.5 ms) and the ratio
Lydia / navrl. Short (about a minute) so it can be run unniced at a quiet moment; `cargo bench
-p navrl-logic --bench compile` is the criterion measurement of the same cases.

Run: python3 bench/logic_sweep.py [--repeat 50] [--navrl-bin PATH]
"""

import argparse
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from logic_python import FAMILIES, ROOT, navrl_binary  # noqa: E402  (the same generators)

# Lydia v0.1.3, seconds, from shared/reference/ltlf/README.md ("Measured here").
LYDIA = {
    "seq_ldlf": {1: 0.001, 3: 0.000, 5: 0.001, 7: 0.001, 9: 0.002, 10: 0.001},
    "conj_f": {1: 0.000, 3: 0.000, 5: 0.001, 7: 0.001, 9: 0.002, 10: 0.003},
    "response": {1: 0.000, 3: 0.001, 5: 0.001, 7: 0.002, 9: 0.002, 10: 0.006},
    "counter": {1: 0.002, 3: 0.005, 5: 0.027, 7: 0.20, 9: 3.6, 10: 16.0},
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=50)
    ap.add_argument("--max-n", type=int, default=10)
    ap.add_argument("--navrl-bin", default=None)
    a = ap.parse_args()
    binary = navrl_binary(a.navrl_bin)
    print(f"# load average at start: {os.getloadavg()[0]:.2f}; {a.repeat} runs per case")
    print("| family | n | states | navrl median ms | navrl min ms | Lydia ms | Lydia / navrl |")
    print("|---|---|---|---|---|---|---|")
    for fam, (logic, make) in FAMILIES.items():
        for n in range(1, a.max_n + 1):
            repeat = a.repeat if fam != "counter" or n < 7 else max(3, a.repeat // 10)
            args = [binary] + (["--ldlf"] if logic == "ldlf" else [])
            p = subprocess.run(
                args + ["--repeat", str(repeat), make(n, "navrl")],
                capture_output=True,
                text=True,
                check=True,
            )
            m = re.match(r"(\d+) states, ([\d.]+) ms median, ([\d.]+) ms min", p.stdout)
            states, med, low = int(m.group(1)), float(m.group(2)), float(m.group(3))
            lyd = LYDIA.get(fam, {}).get(n)
            if lyd is None:
                lcell, ratio = "", ""
            elif lyd == 0:
                lcell, ratio = "0 (< 0.5)", "unknown (Lydia's figure is rounded to 0)"
            else:
                lcell, ratio = f"{lyd * 1e3:g}", f"{lyd * 1e3 / med:.1f}×"
            print(f"| {fam} | {n} | {states} | {med:.3f} | {low:.3f} | {lcell} | {ratio} |",
                  flush=True)


if __name__ == "__main__":
    main()
