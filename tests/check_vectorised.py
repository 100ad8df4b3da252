#!/usr/bin/env python3
"""Checks that every `#pragma omp simd` loop in src/ was vectorised in the build, in every instantiation.

The contact kernels' speed rests on their laws' passes being vectorised (src/contact/kernels.hpp), and a
compiler or a flag can silently leave them scalar: on an AVX2 machine, GCC 12 without -fno-trapping-math
did (docs/model.md), and nothing failed. This reads the reports GCC wrote while it compiled the engine
(-fopt-info-vec-optimized-missed, one file per reported source, CMakeLists.txt) and requires, for each
loop that follows the pragma, from its `for` to the end of its body:
  - at least one "loop vectorized" report (some instantiation was compiled and vectorised), and
  - no "couldn't vectorize loop" report on a line that also has a "loop vectorized" one (an instantiation
    left scalar: GCC places every instantiation's report of a loop at the same statement).
A "couldn't vectorize loop" on another line of the body is a loop GCC derived from it, not the loop itself:
in tallyOverlaps, the scalar remainder that reads the `reduction` clause's per-lane array. Those are listed,
not failed. So a loop that one instantiation reports on another line than the others escapes the check.
Exit 0 when all pass, 1 with a line per failing loop (and the compiler's reasons), 2 on bad usage.
"""
import argparse
import os
import re
import sys

REPORT = re.compile(r"^(?P<file>[^:]+):(?P<line>\d+):\d+: (?P<kind>optimized|missed): (?P<msg>.*)$")


def loop_extent(text, start):
    """Last line (1-based) of the for loop that begins at offset `start`: its header, then its braced body or
    its single statement. Skips // comments; the kernels have no braces in strings."""
    i, depth, n = text.index("(", start), 0, len(text)
    while i < n:  # the header's parentheses
        c = text[i]
        depth += c == "("
        depth -= c == ")"
        i += 1
        if depth == 0:
            break
    while i < n and text[i].isspace():
        i += 1
    braces, parens = 0, 0
    while i < n:
        if text.startswith("//", i):
            i = text.index("\n", i)
            continue
        c = text[i]
        if c == "{":
            braces += 1
        elif c == "}":
            braces -= 1
            if braces == 0:
                break
        elif c == "(":
            parens += 1
        elif c == ")":
            parens -= 1
        elif c == ";" and braces == 0 and parens == 0:
            break  # a single-statement body
        i += 1
    return text.count("\n", 0, i) + 1


def simd_loops(source_dir):
    """(path relative to source_dir, the pragma's line, the loop's last line) of each `#pragma omp simd` loop."""
    loops = []
    for root, _, files in os.walk(os.path.join(source_dir, "src")):
        for name in sorted(files):
            if not name.endswith((".hpp", ".cpp", ".h")):
                continue
            path = os.path.join(root, name)
            with open(path, encoding="utf-8") as f:
                text = f.read()
            for m in re.finditer(r"^[ \t]*#pragma omp simd[^\n]*\n", text, re.M):
                loop = re.compile(r"[ \t]*for\s*\(").match(text, m.end())
                if not loop:
                    raise SystemExit(f"{path}:{text.count(chr(10), 0, m.start()) + 1}: "
                                     "`#pragma omp simd` not followed by a for loop")
                last = loop_extent(text, m.end())
                first = text.count("\n", 0, m.start()) + 1  # GCC may report the loop at its pragma
                loops.append((os.path.relpath(path, source_dir), first, last))
    return loops


def read_reports(report_dir, source_dir):
    """Report lines as (path relative to source_dir, line, kind, message)."""
    entries, names = [], sorted(n for n in os.listdir(report_dir) if n.endswith(".txt"))
    for name in names:
        with open(os.path.join(report_dir, name), encoding="utf-8", errors="replace") as f:
            for line in f:
                m = REPORT.match(line.rstrip("\n"))
                if not m:
                    continue
                path = os.path.relpath(os.path.realpath(os.path.join(source_dir, m["file"])), source_dir)
                entries.append((path, int(m["line"]), m["kind"], m["msg"]))
    return names, entries


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--report-dir", required=True, help="folder of the compiler's -fopt-info reports")
    parser.add_argument("--source-dir", required=True, help="the project's root (holds src/)")
    args = parser.parse_args()
    source_dir = os.path.realpath(args.source_dir)
    if not os.path.isdir(args.report_dir):
        print(f"no report folder {args.report_dir}: build the engine first", file=sys.stderr)
        return 2
    names, entries = read_reports(args.report_dir, source_dir)
    if not names:
        print(f"no report (*.txt) in {args.report_dir}: build the engine first", file=sys.stderr)
        return 2
    loops = simd_loops(source_dir)
    failed = 0
    for path, first, last in loops:
        inside = [e for e in entries if e[0] == path and first <= e[1] <= last]
        vectorised = [e for e in inside if e[2] == "optimized" and "loop vectorized" in e[3]]
        lines = {e[1] for e in vectorised}
        scalar = [e for e in inside if e[2] == "missed" and "couldn't vectorize loop" in e[3]]
        # Without any vectorised report, every scalar one is the loop's own.
        left = [e for e in scalar if e[1] in lines] if vectorised else scalar
        where = f"{path}:{first}-{last}"
        if vectorised and not left:
            derived = sorted({e[1] for e in scalar})
            extra = f"; derived loops left scalar at line {', '.join(map(str, derived))}" if derived else ""
            print(f"ok      {where}: vectorised ({len(vectorised)} reports){extra}")
            continue
        failed += 1
        if not left:
            print(f"FAILED  {where}: no report mentions this loop (is its translation unit among the "
                  f"reported sources in CMakeLists.txt? reports: {', '.join(names)})")
            continue
        reasons = sorted({e[3] for e in inside if e[2] == "missed" and e[3] != "couldn't vectorize loop"})
        print(f"FAILED  {where}: left scalar in {len(left)} report(s); the compiler says: "
              + ("; ".join(reasons[:4]) if reasons else "(no reason given)"))
    print(f"{len(loops) - failed} of {len(loops)} `omp simd` loops vectorised")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
