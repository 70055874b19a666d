#!/usr/bin/python3
"""The README's commands, run as written: every ```sh block that follows a line
`<!-- readme-test: run -->` runs with bash (-e, -o pipefail) from a scratch directory laid
out as a checkout is (build/ and examples/ of this tree, ../shared beside it when it exists),
so that what they write lands in the scratch directory, never in the source tree. A ``` block
after `<!-- readme-test: output -->` is what the run block before it prints: each of its lines
must appear in the output, in order, with every number free to differ (timings) and `...`
standing for any lines. A block that needs ../shared where it is absent prints a SKIPPED line.

Usage: readme_commands.py SOURCE_DIR BUILD_DIR"""
import os
import re
import subprocess
import sys
import tempfile

NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def blocks(readme):
    """(kind, text, line) for each marked block."""
    lines = open(readme).read().split("\n")
    out, i = [], 0
    while i < len(lines):
        m = re.fullmatch(r"<!-- readme-test: (run|output) -->", lines[i].strip())
        if m:
            if not lines[i + 1].startswith("```"):
                sys.exit(f"README.md:{i + 1}: a readme-test marker must come right before a fenced block")
            j = i + 2
            while not lines[j].startswith("```"):
                j += 1
            out.append((m.group(1), "\n".join(lines[i + 2:j]), i + 1))
            i = j
        i += 1
    return out


def shape(line):
    return NUMBER.sub("#", line.rstrip())


def find_in_order(expected, actual):
    """None when every expected line (numbers masked; '...' any lines) is in `actual` in order,
    else the first expected line not found."""
    got = [shape(a) for a in actual]
    at = 0
    for e in expected:
        if e.strip() == "...":
            continue
        want = shape(e)
        while at < len(got) and got[at] != want:
            at += 1
        if at == len(got):
            return e
        at += 1
    return None


def main():
    source, build = sys.argv[1], sys.argv[2]
    readme = os.path.join(source, "README.md")
    shared = os.path.normpath(os.path.join(source, "..", "shared"))
    found = blocks(readme)
    runs = [b for b in found if b[0] == "run"]
    if not runs:
        sys.exit("FAIL: README.md marks no block <!-- readme-test: run -->")
    failed = ran = 0
    last_output = None
    with tempfile.TemporaryDirectory(prefix="parz-readme-") as top:
        checkout = os.path.join(top, "main")
        os.makedirs(os.path.join(checkout, "build"))
        os.symlink(build, os.path.join(checkout, "build", os.path.basename(os.path.normpath(build))))
        os.symlink(os.path.join(source, "examples"), os.path.join(checkout, "examples"))
        if os.path.isdir(shared):
            os.symlink(shared, os.path.join(top, "shared"))
        for kind, text, line in found:
            if kind == "output":
                if last_output == "skipped":
                    print(f"SKIPPED: README.md:{line}: the output of a block skipped above")
                    continue
                if last_output is None:
                    print(f"FAIL: README.md:{line}: an output block with no run block before it")
                    failed += 1
                    continue
                missing = find_in_order(text.split("\n"), last_output)
                if missing is not None:
                    print(f"FAIL: README.md:{line}: the output shown is not what the commands print; "
                          f"no line like {missing!r} (in order) in:\n" + "\n".join(last_output[-40:]))
                    failed += 1
                else:
                    print(f"README.md:{line}: the output shown matches (numbers aside)")
                continue
            if "../shared" in text and not os.path.isdir(shared):
                print(f"SKIPPED: README.md:{line}: needs {shared}, which is absent")
                last_output = "skipped"
                continue
            r = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", text], cwd=checkout, capture_output=True,
                               text=True, timeout=600)
            ran += 1
            last_output = (r.stdout + r.stderr).split("\n")
            if r.returncode != 0:
                print(f"FAIL: README.md:{line}: exit {r.returncode}:\n{text}\n--- output:\n" + "\n".join(last_output[-30:]))
                failed += 1
            else:
                print(f"README.md:{line}: ran ({len(text.splitlines())} lines)")
    if failed:
        sys.exit(1)
    if ran == 0:
        sys.exit("FAIL: no README block ran (every marked block needs ../shared?)")
    print(f"README commands: {ran} blocks ran as written, their outputs as shown")


if __name__ == "__main__":
    main()
