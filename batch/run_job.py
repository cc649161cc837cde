#!/usr/bin/env python3
"""run_job.py STATUS LOG -- COMMAND...: run one facemo stage for the batch workflow.

The command's stderr (facemo's --progress=json lines, warnings and errors) and stdout go to LOG; STATUS
receives what the summary needs whether the stage succeeded or not: exit code, wall seconds, peak
memory and, on failure, facemo's error with its `caused by:` lines (docs/batch.md). Snakemake
deletes a failed job's outputs but not this file. Exits with the command's exit code.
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


def main(argv):
    if len(argv) < 4 or argv[2] != "--":
        sys.stderr.write("usage: run_job.py STATUS LOG -- COMMAND...\n")
        return 2
    status, log, command = argv[0], argv[1], argv[3:]
    for p in (status, log):
        os.makedirs(os.path.dirname(p) or ".", exist_ok=True)
    started = time.time()
    with open(log, "wb") as err:
        try:
            code = subprocess.call(command, stdout=err, stderr=err)
        except OSError as e:
            err.write(("run_job: error: %s: %s\n" % (command[0], e)).encode())
            code = 127
    seconds = time.time() - started
    rss_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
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


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
