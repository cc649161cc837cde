#!/usr/bin/env python3
"""run_job.py STATUS LOG -- COMMAND... [:: STATUS LOG -- COMMAND...]...: run facemo stages for the
batch workflow, in order, stopping at the first that fails.

The command's stderr (facemo's --progress=json lines, warnings and errors) and stdout go to LOG; STATUS
receives what the summary needs whether the stage succeeded or not: exit code, wall seconds, peak
memory and, on failure, facemo's error with its `caused by:` lines (docs/batch.md). Snakemake
deletes a failed job's outputs but not this file. Exits with the exit code of the last command
run. One process for a take's chain of stages: a Python start costs about 20 ms.
"""

import json
import os
import resource
import subprocess
import sys
import time


def error_of(log_path):
    """facemo's error message from the end of a stage's stderr: the `facemo-x: error:` line and
    the `caused by:` lines after it, joined; else the last non-progress line."""
    try:
        with open(log_path, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - 65536))
            lines = f.read().decode("utf-8", "replace").splitlines()
    except OSError:
        return ""
    for i in range(len(lines) - 1, -1, -1):
        if ": error: " in lines[i]:
            parts = [lines[i].split(": error: ", 1)[1].strip()]
            for more in lines[i + 1:]:
                if more.strip().startswith("caused by:"):
                    parts.append(more.strip()[len("caused by:"):].strip())
            return "; ".join(parts)
    plain = [l for l in lines if l.strip() and not l.startswith("{")]
    return plain[-1].strip() if plain else ""


def run_one(status, log, command):
    for p in (status, log):
        os.makedirs(os.path.dirname(p) or ".", exist_ok=True)
    started = time.time()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    with open(log, "wb") as err:
        try:
            code = subprocess.call(command, stdout=err, stderr=err)
        except OSError as e:
            err.write(("run_job: error: %s: %s\n" % (command[0], e)).encode())
            code = 127
    seconds = time.time() - started
    # ru_maxrss of the children is the largest of any child so far: exact for the first stage,
    # and for a later one whenever it is the largest (else the earlier peak, an upper bound).
    rss_kb = max(before, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
    record = {
        "format": "facemo-batch-job",
        "version": 1,
        "command": os.path.basename(command[0]),
        "started_unix": round(started, 3),
        "seconds": round(seconds, 3),
        "max_rss_mb": round(rss_kb / 1024.0, 1),
        "exit": code,
        "error": error_of(log) if code != 0 else "",
    }
    tmp = status + ".tmp"
    with open(tmp, "w") as f:
        json.dump(record, f, indent=1)
    os.replace(tmp, status)
    return code


def main(argv):
    jobs, current = [], []
    for a in argv + ["::"]:
        if a == "::":
            jobs.append(current)
            current = []
        else:
            current.append(a)
    if any(len(j) < 4 or j[2] != "--" for j in jobs):
        sys.stderr.write(__doc__)
        return 2
    code = 0
    for j in jobs:
        code = run_one(j[0], j[1], j[3:])
        if code != 0:
            break
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
