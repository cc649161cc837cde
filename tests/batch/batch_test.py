#!/usr/bin/env python3
"""The batch workflow (docs/batch.md) on a generated archive.

batch_test.py archive DIR BIN   make the archive: 3 sessions of 2 speakers (the synthetic
                                performer under two names), one take's C3D broken, one take left
                                unfinished by a capture (.partial)
batch_test.py local DIR BIN     run it on local cores: the broken take is reported and the rest
                                complete; touching one take's C3D re-runs that take and what
                                depends on it only (Snakemake's own --summary, then the run);
                                excluding the broken take completes its speaker
batch_test.py slurm DIR BIN     the same archive as Slurm jobs on a single-node cluster started
                                here on loopback: outputs identical to the local run's first
                                (exit 77, a skip, where the cluster cannot start)
"""

import filecmp
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import slurm_cluster  # noqa: E402

SKIP = 77
SYNTH_LIST = """# name speaker expression text
anna-happy Anna-K happy The boy was there when the sun rose.
ben-neutral Ben-O neutral A rod is used to catch pink salmon.
"""
BROKEN = "2026-01-07_ben/s012_sad"
UNFINISHED = "2026-01-07_ben/s014_neutral.partial"
TOUCHED = "2026-01-12_anna/s004_happy"  # not Anna's reference take (2026-01-05_anna/s001_neutral)
ROM_TAKE = "2026-01-05_anna/s000_rom"
BEN_TAKE = "2026-01-07_ben/s011_neutral"


class Failure(Exception):
    pass


def check(condition, what):
    if not condition:
        raise Failure(what)
    print("ok: " + what)


def paths(d):
    return {"archive": os.path.join(d, "archive"), "synth": os.path.join(d, "synth.txt"),
            "local": os.path.join(d, "local"), "first": os.path.join(d, "local-first-run"),
            "slurm": os.path.join(d, "slurm")}


def make_archive(d, bin_dir):
    p = paths(d)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    fixture = os.path.join(bin_dir, "facemo-fixture")
    jobs = [
        # Anna: two sessions, the first with reference videos (so its takes are synced).
        ["--out", "2026-01-05_anna", "--subject", "Anna K", "--sentences", "3",
         "--first-sentence", "0", "--seed", "21", "--expressions", "neutral", "happy"],
        ["--out", "2026-01-12_anna", "--subject", "Anna K", "--sentences", "2",
         "--first-sentence", "3", "--seed", "22", "--expressions", "neutral", "happy",
         "--no-video"],
        ["--out", "2026-01-07_ben", "--subject", "Ben O", "--sentences", "3",
         "--first-sentence", "10", "--seed", "23", "--expressions", "neutral", "sad",
         "--no-video"],
    ]
    procs = []
    for args in jobs:
        args[1] = os.path.join(p["archive"], args[1])
        procs.append(subprocess.Popen([fixture, "--quiet", "--jobs", "1"] + args,
                                      stdout=subprocess.DEVNULL))
    for proc in procs:
        if proc.wait() != 0:
            raise Failure("facemo-fixture failed")
    # Anna's range of motion, recorded in her first session: her calibration (not a take to learn
    # speech from), with which her takes go onto the head.
    if subprocess.run([fixture, "--quiet", "--out", os.path.join(p["archive"], "2026-01-05_anna"),
                       "--rom", ROM_TAKE.split("/")[1], "--subject", "Anna K", "--seed", "21"],
                      stdout=subprocess.DEVNULL).returncode != 0:
        raise Failure("facemo-fixture --rom failed")
    # A C3D whose first block is damaged, with a manifest that agrees with the damaged bytes (as
    # a re-export by a faulty tool would leave it): the C3D reader is what refuses it.
    take = os.path.join(p["archive"], BROKEN)
    with open(os.path.join(take, "take.c3d"), "rb") as f:
        data = bytearray(f.read())
    data[1] = 0
    data = bytes(data[:len(data) // 3])
    with open(os.path.join(take, "take.c3d"), "wb") as f:
        f.write(data)
    with open(os.path.join(take, "take.json")) as f:
        m = json.load(f)
    m["files"]["markers"].update(bytes=len(data), sha256=hashlib.sha256(data).hexdigest())
    with open(os.path.join(take, "take.json"), "w") as f:
        json.dump(m, f, indent=2)
    # What a crashed capture leaves (docs/capture.md): a .partial take folder with its journal.
    os.makedirs(os.path.join(p["archive"], UNFINISHED))
    with open(os.path.join(p["archive"], UNFINISHED, "journal.mks"), "wb") as f:
        f.write(b"MKS1")
    with open(p["synth"], "w") as f:
        f.write(SYNTH_LIST)
    print("archive in " + p["archive"])


def batch(bin_dir, d, out, *extra, env=None):
    p = paths(d)
    face = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "fixtures", "face",
                        "default-face.glb")
    command = [os.path.join(bin_dir, "facemo-batch"), p["archive"], "-o", out, "--cores", "2",
               "--corrections", "festival", "--synth", p["synth"],
               "--retarget-face", os.path.abspath(face)] + list(extra)
    started = time.time()
    r = subprocess.run(command, capture_output=True, text=True, env=env)
    print("$ %s  (exit %d, %.1f s)" % (" ".join(command), r.returncode, time.time() - started))
    with open(os.path.join(out, "run-%d.log" % int(started * 1000)), "w") as f:
        f.write(r.stdout + r.stderr)
    summary = None
    if os.path.exists(os.path.join(out, "summary.json")):
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
    return r, summary, started


def pending(d, out):
    """Outputs Snakemake would make or remake now, by its own --summary (plan 'update pending')."""
    r = subprocess.run(["snakemake", "--snakefile", os.path.join(ROOT, "batch", "Snakefile"),
                        "--directory", out, "--configfile", os.path.join(out, "batch-config.json"),
                        "--summary"], capture_output=True, text=True)
    if r.returncode != 0:
        raise Failure("snakemake --summary failed: " + r.stderr[-2000:])
    rows = [line.split("\t") for line in r.stdout.splitlines()[1:] if line.strip()]
    return {row[0] for row in rows if row[-1] == "update pending"}


def ran_since(out, t):
    """The jobs whose status record says they started at or after t: {'rule key'}."""
    ran = set()
    for dirpath, _, files in os.walk(os.path.join(out, "status")):
        for name in files:
            path = os.path.join(dirpath, name)
            with open(path) as f:
                if json.load(f)["started_unix"] >= t:
                    rel = os.path.relpath(path, os.path.join(out, "status"))[:-len(".json")]
                    rule, _, key = rel.partition("/")
                    ran.add(rule + " " + key)
    return ran


def check_first_run(r, s, out):
    check(r.returncode == 1, "a run with a broken take exits 1 (got %d)" % r.returncode)
    check(s is not None, "the run wrote summary.json")
    takes = {t["take"]: t for t in s["takes"]}
    check(s["takes_done"] == 16 and s["takes_failed"] == 2,
          "16 takes done (Anna's ROM among them), 2 failed (done %d, failed %d)"
          % (s["takes_done"], s["takes_failed"]))
    check(os.path.isfile(os.path.join(out, "calibrations", ROM_TAKE, "calibration.json")),
          "Anna's ROM take became her calibration")
    retarget = {r["take"]: r for r in s["retarget"]}
    check(len(retarget) == 16 and sum(r["state"] == "done" for r in retarget.values()) == 15
          and retarget[BROKEN]["state"] == "not run",
          "every take that got through is on the head, the broken one not (%s)"
          % sorted((k, r["state"]) for k, r in retarget.items() if r["state"] != "done"))
    with open(os.path.join(out, "retarget", TOUCHED, "report.md")) as f:
        check("ROM calibration calibrations/" + ROM_TAKE in f.read(),
              "Anna's take went onto the head through her calibration")
    with open(os.path.join(out, "retarget", BEN_TAKE, "report.md")) as f:
        check("marked vertices" in f.read(), "Ben's (no ROM) through the head's marked vertices")
    b = takes[BROKEN]
    check(b["state"] == "failed" and b["stage"] == "clean" and "take.c3d" in b["reason"]
          and "C3D" in b["reason"], "the broken take failed at clean, with the C3D reader's "
          "reason: " + b.get("reason", ""))
    check(os.path.isfile(os.path.join(out, b["log"])), "its log is kept: " + b["log"])
    u = takes[UNFINISHED]
    check(u["state"] == "failed" and "--recover" in u["reason"],
          "the unfinished capture is reported with how to recover it")
    anna = {sp["speaker"]: sp for sp in s["speakers"]}["Anna-K"]
    ben = {sp["speaker"]: sp for sp in s["speakers"]}["Ben-O"]
    check(all(m["state"] == "done" for m in anna["models"].values()) and anna["takes"] == 10,
          "Anna K's three models learned from her 10 takes of 2 sessions")
    check(all(m["state"] == "not run" and BROKEN in m["reason"] for m in ben["models"].values()),
          "Ben O's models wait for his broken take, named in the reason")
    synth = {x["name"]: x for x in s["synth"]}
    check(synth["anna-happy"]["state"] == "done" and synth["ben-neutral"]["state"] == "not run",
          "Anna's sentence is synthesised, Ben's waits for his models")
    for stage in ("sync", "clean", "normalize", "align", "learn coart", "synth"):
        check(s["stages"].get(stage, {}).get("jobs", 0) > 0 and s["stages"][stage]["seconds"] > 0,
              "the summary times stage %s" % stage)
    for key, t in takes.items():
        if t["state"] == "done" and key != ROM_TAKE:
            folder = os.path.join(out, "takes", key)
            check(all(os.path.isfile(os.path.join(folder, f)) for f in
                      ("take.json", "take.c3d", "phones.lab", "alignment.TextGrid",
                       "head_pose.csv")), "%s: an aligned, normalized take folder" % key)
    synced = [k for k in takes if k.startswith("2026-01-05_anna/") and k != ROM_TAKE]
    check(all(os.path.isfile(os.path.join(out, "takes", k + ".sync.json")) for k in synced),
          "the takes with reference video have their sync.json")
    with open(os.path.join(out, "logs", "clean", TOUCHED + ".log")) as f:
        lines = [json.loads(l) for l in f if l.startswith("{")]
    check(any(l.get("event") == "end" for l in lines), "a job's log keeps facemo's progress lines")
    with open(os.path.join(out, "summary.md")) as f:
        md = f.read()
    check(BROKEN in md and "| align |" in md, "summary.md lists the failure and the stage times")
    check(os.path.isfile(os.path.join(out, "synth", "anna-happy", "face.glb")),
          "the synthesis folder holds face.glb")


def local(d, bin_dir):
    p = paths(d)
    shutil.rmtree(p["local"], ignore_errors=True)
    shutil.rmtree(p["first"], ignore_errors=True)
    r, s, _ = batch(bin_dir, d, p["local"])
    check_first_run(r, s, p["local"])
    shutil.copytree(p["local"], p["first"], symlinks=True)

    # Nothing changed: nothing of Anna's is pending; Ben's models and sentence still are.
    before = pending(d, p["local"])
    check(not any("Anna-K" in x or "anna" in x for x in before),
          "a second look finds nothing of Anna's to do (pending: %s)" % sorted(before))

    # One take's C3D re-written (same bytes, newer time): that take and what depends on it.
    time.sleep(1.1)
    os.utime(os.path.join(p["archive"], TOUCHED, "take.c3d"))
    after = pending(d, p["local"]) - before
    expect = {"takes/" + TOUCHED, "retarget/" + TOUCHED,
              "speakers/Anna-K/learn-session", "speakers/Anna-K/models/coart",
              "speakers/Anna-K/models/expr", "speakers/Anna-K/models/visemes", "synth/anna-happy"}
    check(after == expect, "touching %s makes pending exactly its chain, Anna's models and her "
          "sentence (Snakemake --summary: %s)" % (TOUCHED, sorted(after)))
    r, s, t = batch(bin_dir, d, p["local"])
    ran = ran_since(p["local"], t)
    expect_ran = {"clean " + TOUCHED, "normalize " + TOUCHED, "align " + TOUCHED,
                  "retarget " + TOUCHED,
                  "learn Anna-K/coart", "learn Anna-K/expr", "learn Anna-K/visemes",
                  "synth anna-happy", "clean " + BROKEN}
    check(ran == expect_ran, "the re-run ran that take, Anna's models, her sentence and the retry "
          "of the broken take only (%s)" % sorted(ran))
    check(s["takes_processed_this_run"] == 1, "the summary counts 1 take processed this run")
    same = filecmp.cmp(os.path.join(p["first"], "takes", TOUCHED, "take.c3d"),
                       os.path.join(p["local"], "takes", TOUCHED, "take.c3d"), shallow=False)
    check(same, "the re-processed take's C3D is byte-identical to the first run's")

    # The broken take and the unfinished capture left out: Ben's models and sentence follow.
    r, s, t = batch(bin_dir, d, p["local"], "--exclude", BROKEN, "--exclude", UNFINISHED)
    check(r.returncode == 0 and s["failures"] == 0,
          "with both excluded the run succeeds (exit %d, failures %s)" % (r.returncode,
                                                                         s and s["failures"]))
    ran = ran_since(p["local"], t)
    check(ran == {"learn Ben-O/coart", "learn Ben-O/expr", "learn Ben-O/visemes",
                  "synth ben-neutral"}, "and runs Ben's models and sentence only (%s)" % sorted(ran))
    check(s["excluded"] == sorted([BROKEN, UNFINISHED]), "the summary names what was excluded")


# What the two runs may differ in: logs, job records and timings, Snakemake's own metadata, the
# configuration that names the output folder, and each test run's terminal log; inside the
# outputs, the preview's drawing time that a synthesis report states.
VOLATILE = {"logs", "status", ".snakemake", "summary.json", "summary.md", "plan.json",
            "batch-config.json"}
TIMING = re.compile(rb"[0-9.]+ ms a frame")


def same_file(a, b):
    if filecmp.cmp(a, b, shallow=False):
        return True
    if os.path.basename(a) != "report.md":
        return False
    with open(a, "rb") as fa, open(b, "rb") as fb:
        return TIMING.sub(b"T ms a frame", fa.read()) == TIMING.sub(b"T ms a frame", fb.read())


def compare_trees(a, b, rel=""):
    diffs = []
    names_a = {n for n in os.listdir(os.path.join(a, rel)) if not (rel == "" and (
        n in VOLATILE or n.startswith("run-")))}
    names_b = {n for n in os.listdir(os.path.join(b, rel)) if not (rel == "" and (
        n in VOLATILE or n.startswith("run-")))}
    diffs += ["only in local: " + os.path.join(rel, n) for n in names_a - names_b]
    diffs += ["only in slurm: " + os.path.join(rel, n) for n in names_b - names_a]
    for n in sorted(names_a & names_b):
        pa, pb, r = os.path.join(a, rel, n), os.path.join(b, rel, n), os.path.join(rel, n)
        if os.path.islink(pa) or os.path.islink(pb):
            if os.readlink(pa) != os.readlink(pb):
                diffs.append("link differs: " + r)
        elif os.path.isdir(pa):
            diffs += compare_trees(a, b, r)
        elif not same_file(pa, pb):
            diffs.append("differs: " + r)
    return diffs


def slurm(d, bin_dir):
    p = paths(d)
    if not os.path.isdir(p["first"]):
        raise Failure("the local run's outputs are missing (run the local test first)")
    cluster = slurm_cluster.SlurmCluster(os.path.join(d, "cluster"))
    try:
        cluster.start()
    except slurm_cluster.Unavailable as e:
        cluster.stop()
        print("SKIP: a Slurm cluster cannot start here: %s" % e)
        return SKIP
    try:
        shutil.rmtree(p["slurm"], ignore_errors=True)
        # CI=true is Snakemake's own switch for polling job states every second instead of every
        # ten (snakemake/executors: sleep()); the jobs and their scheduling are Slurm's as ever.
        env = dict(cluster.env, CI="true")
        r, s, _ = batch(bin_dir, d, p["slurm"], "--profile", "slurm", env=env)
        check_first_run(r, s, p["slurm"])
        slurm_logs = os.listdir(os.path.join(p["slurm"], "logs", "slurm"))
        check(len(slurm_logs) >= 10, "the jobs ran as Slurm jobs (%d job logs)" % len(slurm_logs))
        acct = subprocess.run(["scontrol", "show", "job", "-o"], env=cluster.env,
                              capture_output=True, text=True).stdout
        check("JobName=facemo-" in acct, "slurmctld knows the facemo jobs")
        diffs = compare_trees(p["first"], p["slurm"])
        check(not diffs, "the Slurm run's outputs are byte-identical to the local run's "
              "(%s)" % "; ".join(diffs[:10]))
    finally:
        cluster.stop()
    return 0


ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("archive", "local", "slurm"):
        sys.stderr.write(__doc__)
        sys.exit(2)
    what, folder, bin_dir = sys.argv[1], os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    if not shutil.which("snakemake"):
        print("SKIP: snakemake is not installed (Debian's snakemake; ./facemo deps installs it)")
        sys.exit(SKIP)
    try:
        if what == "archive":
            make_archive(folder, bin_dir)
            code = 0
        elif what == "local":
            local(folder, bin_dir)
            code = 0
        else:
            code = slurm(folder, bin_dir)
    except Failure as e:
        print("FAIL: " + str(e))
        code = 1
    sys.exit(code)
