#!/usr/bin/env python3
"""facemo-batch ARCHIVE -o OUT: every take of every session of ARCHIVE through sync, clean,
normalize and align, then each speaker's models, then an optional synthesis list; scheduled by
Snakemake on this machine's cores or, with --profile slurm, as Slurm jobs (docs/batch.md).

Re-running with the same OUT reprocesses only what changed takes reach. A take that fails is
reported and the others go on; the run ends with OUT/summary.md and a non-zero exit when anything
failed.
"""

import argparse
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.realpath(__file__))
sys.path.insert(0, HERE)
import summary as facemo_summary  # noqa: E402


def parse(argv):
    p = argparse.ArgumentParser(
        prog="facemo-batch", description=__doc__.split("\n\n")[0],
        epilog="Arguments after -- go to Snakemake as they are (e.g. -- --forceall).")
    p.add_argument("archive", help="folder of session folders of take folders")
    p.add_argument("-o", "--out", required=True,
                   help="output folder (created; a re-run updates it in place)")
    p.add_argument("--bin", default=os.environ.get("FACEMO_BIN", ""),
                   help="folder of the facemo executables (default: beside this command)")
    p.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                   help="local cores to use (default: all)")
    p.add_argument("--profile", default="local",
                   help="local, slurm (batch/profiles/) or a Snakemake profile folder")
    p.add_argument("--retarget-face", default="",
                   help="every take onto this head (facemo-retarget): with its speaker's ROM "
                        "calibration when the archive holds a ROM take of theirs")
    p.add_argument("--synth", default="",
                   help="synthesis list: lines 'NAME SPEAKER EXPRESSION TEXT'")
    p.add_argument("--exclude", action="append", default=[], metavar="SESSION/TAKE",
                   help="leave a take out (repeatable)")
    p.add_argument("--reference", action="append", default=[], metavar="SPEAKER=SESSION/TAKE",
                   help="the neutral take a speaker's heads are normalized onto "
                        "(default: their first neutral take)")
    p.add_argument("--corrections", default="none",
                   help="facemo-align's boundary corrections: none, festival or a table file")
    p.add_argument("--no-strict", action="store_true",
                   help="accept ambiguous sync offsets and low-confidence alignments")
    p.add_argument("-n", "--dry-run", action="store_true",
                   help="list the jobs a run would do, and why, without running them")
    extra = []
    if "--" in argv:
        i = argv.index("--")
        argv, extra = argv[:i], argv[i + 1:]
    a = p.parse_args(argv)
    a.snakemake_args = extra
    return a


def fail(field, value, expected):
    sys.stderr.write("facemo-batch: error: %s %s: expected %s\n" % (field, value, expected))
    sys.exit(2)


def main(argv):
    a = parse(argv)
    archive = os.path.abspath(a.archive)
    out = os.path.abspath(a.out)
    bin_dir = os.path.abspath(a.bin or HERE)
    if not os.path.isdir(archive):
        fail("ARCHIVE", archive, "a folder of session folders")
    for exe in ("facemo-sync", "facemo-clean", "facemo-normalize", "facemo-align", "facemo-learn",
                "facemo-synth", "facemo-retarget"):
        if not os.access(os.path.join(bin_dir, exe), os.X_OK):
            fail("--bin", bin_dir, "the folder of the facemo executables (no %s there)" % exe)
    if a.cores < 1:
        fail("--cores", a.cores, "at least 1")
    profile = os.path.join(HERE, "profiles", a.profile)
    if not os.path.isdir(profile):
        profile = os.path.abspath(a.profile)
    if not os.path.isfile(os.path.join(profile, "config.yaml")):
        fail("--profile", a.profile, "local, slurm or a folder with a Snakemake config.yaml")
    references = {}
    for r in a.reference:
        speaker, _, take = r.partition("=")
        if not speaker or "/" not in take:
            fail("--reference", r, "SPEAKER=SESSION/TAKE")
        references[speaker] = take
    for e in a.exclude:
        if e.count("/") != 1:
            fail("--exclude", e, "SESSION/TAKE")
    if a.synth and not os.path.isfile(a.synth):
        fail("--synth", a.synth, "a file of 'NAME SPEAKER EXPRESSION TEXT' lines")
    if a.retarget_face and not os.path.isfile(a.retarget_face):
        fail("--retarget-face", a.retarget_face, "a head (.glb or .gltf with morph targets)")
    os.makedirs(os.path.join(out, "logs", "slurm"), exist_ok=True)
    config = {"archive": archive, "bin": bin_dir, "exclude": sorted(a.exclude),
              "reference": references, "corrections": a.corrections, "strict": not a.no_strict,
              "synth": os.path.abspath(a.synth) if a.synth else "",
              "retarget_face": os.path.abspath(a.retarget_face) if a.retarget_face else ""}
    config_path = os.path.join(out, "batch-config.json")
    with open(config_path + ".partial", "w") as f:
        json.dump(config, f, indent=1, sort_keys=True)
    os.replace(config_path + ".partial", config_path)
    command = ["snakemake", "--snakefile", os.path.join(HERE, "Snakefile"), "--directory", out,
               "--configfile", config_path, "--profile", profile, "--cores", str(a.cores)]
    if a.dry_run:
        command += ["--dry-run", "--reason"]
    command += a.snakemake_args
    if not a.dry_run:
        for stale in ("summary.json", "summary.md"):
            if os.path.exists(os.path.join(out, stale)):
                os.remove(os.path.join(out, stale))
    try:
        code = subprocess.call(command)
    except FileNotFoundError:
        sys.stderr.write("facemo-batch: error: snakemake: not found (./facemo deps installs it)\n")
        return 1
    if a.dry_run:
        return code
    if not os.path.exists(os.path.join(out, "summary.json")):
        return code or 1  # Snakemake stopped before running anything; it said why
    # The workflow's handlers printed the summary; its failures decide the exit code (a take that
    # never entered the workflow, e.g. an unreadable take.json, does not fail Snakemake).
    with open(os.path.join(out, "summary.json")) as f:
        failures = json.load(f)["failures"]
    return 1 if failures or code else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
