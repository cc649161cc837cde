#!/usr/bin/env python3
"""Runs every ```sh block of the given Markdown files as written, from the repository root.

Blocks run in order, each in its own `bash -euo pipefail`. A block whose first line is
`# needs: PATH` runs only when PATH exists (relative to the root) and is reported as skipped
otherwise. A block made only of `./facemo ...` lines is the entry script itself (what runs this
test), reported and not run. A line `# expect: TEXT` in a block says what the block prints (on
stdout or stderr); the test checks it. `build/bin/` in a command is this build's bin folder.

  command_blocks.py --root REPO --bin BUILD/bin FILE.md...
Exit 0 when every block that ran succeeded; 1 with the block, its exit code and output otherwise.
"""
import argparse
import os
import re
import subprocess
import sys


def blocks(path):
    """(line number, text) of each ```sh block."""
    out, current, start = [], None, 0
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if current is None:
                if re.match(r"^```sh\s*$", line):
                    current, start = [], n + 1
            elif line.startswith("```"):
                out.append((start, "".join(current)))
                current = None
            else:
                current.append(line)
    if current is not None:
        raise SystemExit(f"{path}:{start}: a ```sh block is not closed")
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--root", required=True)
    p.add_argument("--bin", required=True)
    p.add_argument("files", nargs="+")
    a = p.parse_args()
    root = os.path.abspath(a.root)
    bin_dir = os.path.abspath(a.bin)
    ran = skipped = 0
    for rel in a.files:
        path = os.path.join(root, rel)
        found = blocks(path)
        if not found:
            print(f"{rel}: no ```sh block")
            return 1
        for line, text in found:
            where = f"{rel}:{line}"
            lines = [l for l in text.splitlines() if l.strip()]
            needs = re.match(r"^#\s*needs:\s*(\S+)", lines[0]) if lines else None
            if needs and not os.path.exists(os.path.join(root, needs.group(1))):
                print(f"{where}: skipped, needs {needs.group(1)}")
                skipped += 1
                continue
            commands = [l for l in lines if not l.lstrip().startswith("#")]
            if commands and all(l.startswith("./facemo ") for l in commands):
                print(f"{where}: skipped, the entry script itself ({commands[0].split('#')[0].strip()}, ...)")
                skipped += 1
                continue
            script = text
            if bin_dir != os.path.join(root, "build", "bin"):
                script = re.sub(r"(?<![\w/.])build/bin/", bin_dir + "/", script)
            r = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=root,
                               capture_output=True, text=True)
            if r.returncode != 0:
                print(f"{where}: exit {r.returncode}\n--- block ---\n{text}--- stdout ---\n"
                      f"{r.stdout[-4000:]}--- stderr ---\n{r.stderr[-4000:]}")
                return 1
            said = r.stdout + r.stderr
            for l in lines:
                m = re.match(r"^\s*#\s*expect:\s*(.+?)\s*$", l)
                if m and m.group(1) not in said:
                    print(f"{where}: expected '{m.group(1)}' in the output\n--- block ---\n{text}"
                          f"--- stdout ---\n{r.stdout[-4000:]}--- stderr ---\n{r.stderr[-4000:]}")
                    return 1
            print(f"{where}: ok")
            ran += 1
    print(f"{ran} blocks ran, {skipped} skipped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
