#!/usr/bin/env python3
"""navrl-logic against the Python LTLf/LDLf-to-DFA tools a user would otherwise pick.

Compiles the benchmark families of shared/reference/ltlf/README.md (seq_ldlf, seq_ltlf, conj_f,
response, counter; n = 1..N) with navrl-logic and, side by side in the same run, with

- flloat 0.3.0 (pure Python; PyPI `flloat`), LTLf and LDLf;
- LTLf2DFA 2.0.0 (PyPI `ltlf2dfa`), which writes a MONA program and runs Debian's `mona`;
- navrl itself from Python (`--tools navrl-py`, needs `pip install ./python`):
  `navrl.logic.compile` timed in a fresh interpreter exactly as the other Python tools are,
  so the Python rows compare like for like (call overhead and the DFA's Python object included);

each tool case in its own subprocess with a wall-clock timeout, and prints one table with the
times and the ratio tool / navrl. navrl's time is the median of repeated compilations by the
crate's `one` example (construction of the minimal DFA, nothing printed); the Python tools are
timed once per case around their construction call, after a warm-up compilation of `a` in the
same interpreter (for LTLf2DFA that includes writing and
running the MONA program and reading back its DFA as DOT text, which is how it returns it).
Lydia (C++) has no package here; its figures are in the reference README.

Setup (once):  pip install flloat ltlf2dfa && apt-get install mona
Run:           python3 bench/logic_python.py [--max-n 10] [--timeout 60] [--families a,b]
Needs the crate's example built; the script runs
`cargo build --release -p navrl-logic --example one` itself unless --navrl-bin is given.
"""

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
COUNTER_DIR = os.path.join(ROOT, "crates", "navrl-logic", "tests", "data")


# --- the families, in each tool's syntax -----------------------------------------------------


def seq_ldlf(n, tool):
    items = [f"(!c{i})*; c{i}" for i in range(1, n + 1)]
    return f"<{'; '.join(items)}>end"


def seq_ltlf(n, tool):
    strong = "X[!]" if tool == "navrl" else "X"
    f = f"(c{n} & last)"
    for i in range(n - 1, 0, -1):
        f = f"(c{i} & {strong}(!c{i + 1} U {f}))"
    return f"!c1 U {f}"


def conj_f(n, tool):
    return " & ".join(f"F(p{i})" for i in range(1, n + 1))


def response(n, tool):
    return " & ".join(f"G(a{i} -> F(b{i}))" for i in range(1, n + 1))


def counter(n, tool):
    with open(os.path.join(COUNTER_DIR, f"counter_{n:02d}.ltlf")) as fh:
        text = fh.read().strip()
    if tool == "navrl":
        return text
    # Lydia syntax -> LTLf2DFA/flloat: weak `X` is `WX`, strong `X[!]` is `X`. Every binary
    # operator in these files is parenthesised or associative, so precedence does not differ.
    text = re.sub(r"\bX\b(?!\[)", "WX", text)
    text = text.replace("X[!]", "X").replace("&&", "&").replace("||", "|")
    return text


FAMILIES = {
    "seq_ldlf": ("ldlf", seq_ldlf),
    "seq_ltlf": ("ltlf", seq_ltlf),
    "conj_f": ("ltlf", conj_f),
    "response": ("ltlf", response),
    "counter": ("ltlf", counter),
}

# --- the Python tools, each run in a fresh interpreter ----------------------------------------

FLLOAT = r"""
import json, sys, time
logic, formula = sys.argv[1], sys.argv[2]
if logic == "ltlf":
    from flloat.parser.ltlf import LTLfParser as P
else:
    from flloat.parser.ldlf import LDLfParser as P
P()("a").to_automaton()  # warm-up: lazy imports and caches are not the formula's cost
f = P()(formula)
t = time.perf_counter()
dfa = f.to_automaton()
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "states": len(dfa.states)}))
"""

LTLF2DFA = r"""
import json, re, sys, time
from ltlf2dfa.parser.ltlf import LTLfParser
LTLfParser()("a").to_dfa()  # warm-up
f = LTLfParser()(sys.argv[2])
t = time.perf_counter()
dot = f.to_dfa()
dt = time.perf_counter() - t
# States of the DOT output, without MONA's extra initial node `init`.
states = {int(s) for s in re.findall(r"^\s*(\d+)\s*(?:->|\[|;)", dot, re.M)}
print(json.dumps({"seconds": dt, "states": len(states)}))
"""

NAVRL_PY = r"""
import json, sys, time
import navrl.logic as L
logic, formula = sys.argv[1], sys.argv[2]
L.compile("a", logic=logic)  # warm-up, as for the other tools
t = time.perf_counter()
dfa = L.compile(formula, logic=logic)
dt = time.perf_counter() - t
print(json.dumps({"seconds": dt, "states": dfa.num_states}))
"""

TOOLS = {
    "navrl-py": (NAVRL_PY, {"ltlf", "ldlf"}),
    "flloat": (FLLOAT, {"ltlf", "ldlf"}),
    "ltlf2dfa": (LTLF2DFA, {"ltlf"}),
}


def run_tool(code, logic, formula, timeout):
    """(seconds, states) or a short reason string."""
    try:
        p = subprocess.run(
            [sys.executable, "-c", code, logic, formula],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        return f"> {timeout:g} s"
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["failed"])[-1]
        return "error: " + last[:60]
    try:
        out = json.loads(p.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return "no output"
    return out["seconds"], out["states"]


def run_navrl(binary, logic, formula, repeat, timeout):
    args = [binary] + (["--ldlf"] if logic == "ldlf" else []) + ["--repeat", str(repeat), formula]
    try:
        p = subprocess.run(args, capture_output=True, text=True, timeout=timeout * repeat)
    except subprocess.TimeoutExpired:
        return "timeout"
    m = re.match(r"(\d+) states, ([\d.]+) ms median", p.stdout.strip())
    if p.returncode != 0 or not m:
        return "error: " + (p.stderr.strip().splitlines() or ["failed"])[-1][:60]
    return float(m.group(2)) / 1e3, int(m.group(1))


def fmt(x):
    if isinstance(x, str):
        return x
    s, _ = x
    return f"{s * 1e3:.3f} ms" if s < 1 else f"{s:.2f} s"


def navrl_binary(given=None):
    """The `one` example's path: `given`, or built now (release) in the cargo target dir."""
    if given is not None:
        return given
    target = os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target"))
    subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "navrl-logic", "--example", "one"],
        cwd=ROOT,
        check=True,
    )
    return os.path.join(target, "release", "examples", "one")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--max-n", type=int, default=10)
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per tool case")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument(
        "--tools",
        default="flloat,ltlf2dfa",
        help=f"comma-separated, of {','.join(TOOLS)}; ratios are tool / navrl-py when navrl-py "
        "is among them (navrl-py's own: / navrl in Rust), else tool / navrl (Rust)",
    )
    ap.add_argument("--navrl-bin", default=None, help="path of the built `one` example")
    ap.add_argument("--json", default=None, help="also write the results to this file")
    a = ap.parse_args()

    binary = navrl_binary(a.navrl_bin)
    tools = [t for t in a.tools.split(",") if t]
    tools.sort(key=lambda t: t != "navrl-py")  # first: the others compare against it
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    print(f"# load average at start: {load:.2f}; timeout {a.timeout:g} s per tool case")
    head = ["family", "n", "navrl (states, median)"]
    for t in tools:
        head += [f"{t} (states, time)", f"{t}/navrl"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    results = []
    for fam in a.families.split(","):
        logic, make = FAMILIES[fam]
        skip = {t: False for t in tools}  # after a timeout, larger n are skipped
        for n in range(1, a.max_n + 1):
            nav = run_navrl(binary, logic, make(n, "navrl"), 20, a.timeout)
            row = [fam, str(n), (f"{nav[1]}, " if not isinstance(nav, str) else "") + fmt(nav)]
            rec = {"family": fam, "n": n, "navrl": nav}
            for t in tools:
                code, logics = TOOLS[t]
                if logic not in logics:
                    r = "n/a (no LDLf)"
                elif skip[t]:
                    r = "skipped (smaller n timed out)"
                else:
                    syntax = "navrl" if t == "navrl-py" else t
                    r = run_tool(code, logic, make(n, syntax), a.timeout)
                    if isinstance(r, str) and r.startswith(">"):
                        skip[t] = True
                rec[t] = r
                cell = (f"{r[1]}, " if not isinstance(r, str) else "") + fmt(r)
                # With navrl-py in the run, the other Python tools compare against it (the
                # same interpreter overhead on both sides); navrl-py against the Rust side.
                base = nav
                if t != "navrl-py" and "navrl-py" in rec and not isinstance(rec["navrl-py"], str):
                    base = rec["navrl-py"]
                if isinstance(nav, str):
                    ratio = ""
                elif isinstance(r, str):
                    timed_out = r.startswith(">") or r.startswith("skipped")
                    ratio = f"> {a.timeout / base[0]:,.0f}×" if timed_out else ""
                else:
                    ratio = f"{r[0] / base[0]:,.0f}×"
                row += [cell, ratio]
            results.append(rec)
            print("| " + " | ".join(row) + " |", flush=True)
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
