#!/usr/bin/env python3
"""batch_bench.py BIN OUT.json SCRATCH: takes per minute of facemo-batch on 1 and 2 cores for a
48-take archive, against the demo's serial loop over the same takes in the same run
(docs/benchmarks.md).

The archive: 2 speakers x 2 sessions x 6 sentences x neutral and happy = 48 takes, every take with
its reference video (so every take is synced). Both ways run the same stages with the same
options: sync --strict, clean, normalize onto the speaker's first neutral take, align (festival
corrections), then each speaker's coart, expr and visemes. The serial loop is fixtures/demo's:
one executable at a time, facemo-align once per session folder (--session, one decoder start).
Also timed: a re-run of the batch with nothing changed, and one after one take's C3D is touched.
"""

import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import time

SESSIONS = [("2026-02-02_anna", "Anna K", 0, 31), ("2026-02-09_anna", "Anna K", 6, 32),
            ("2026-02-03_ben", "Ben O", 12, 33), ("2026-02-10_ben", "Ben O", 18, 34)]


def machine():
    model = ""
    with open("/proc/cpuinfo") as f:
        for line in f:
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    with open("/proc/meminfo") as f:
        mem = int(f.readline().split()[1]) / 1024 / 1024
    return "%s, %d cores, %.0f GiB, %s" % (model, os.cpu_count(), mem, platform.platform())


def run(command, **kw):
    r = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, **kw)
    if r.returncode != 0:
        sys.exit("bench batch: %s failed: %s" % (" ".join(command), r.stderr[-1500:]))


def make_archive(bin_dir, archive):
    procs = []
    for name, subject, first, seed in SESSIONS:
        procs.append(subprocess.Popen(
            [os.path.join(bin_dir, "facemo-fixture"), "--quiet", "--jobs", "1", "--out",
             os.path.join(archive, name), "--subject", subject, "--sentences", "6",
             "--first-sentence", str(first), "--seed", str(seed), "--expressions", "neutral",
             "happy"], stdout=subprocess.DEVNULL))
        if len(procs) == 2:
            for p in procs:
                p.wait()
            procs = []
    for p in procs:
        p.wait()


def serial_loop(bin_dir, archive, out):
    """fixtures/demo's loop, per speaker (its reference: the first neutral take)."""
    b = lambda exe: os.path.join(bin_dir, exe)  # noqa: E731
    for speaker in ("anna", "ben"):
        sessions = [s[0] for s in SESSIONS if s[0].endswith(speaker)]
        ref = None
        for s in sessions:
            for take in sorted(os.listdir(os.path.join(archive, s))):
                t = os.path.join(archive, s, take)
                if not os.path.isfile(os.path.join(t, "take.json")):
                    continue
                os.makedirs("%s/%s" % (out, s), exist_ok=True)
                run([b("facemo-sync"), "--quiet", "--strict", t + "/take.wav", t + "/video.mp4",
                     "-o", "%s/%s/%s.sync.json" % (out, s, take)])
                run([b("facemo-clean"), "--quiet", t, "-o", "%s/clean/%s/%s" % (out, s, take)])
                if ref is None and take.endswith("_neutral"):
                    ref = "%s/clean/%s/%s" % (out, s, take)
        learn = os.path.join(out, "learn-" + speaker)
        os.makedirs(learn)
        for s in sessions:
            for take in sorted(os.listdir("%s/clean/%s" % (out, s))):
                run([b("facemo-normalize"), "--quiet", "%s/clean/%s/%s" % (out, s, take),
                     "--reference", ref, "-o", "%s/norm/%s/%s" % (out, s, take)])
            run([b("facemo-align"), "--quiet", "--session", "%s/norm/%s" % (out, s), "-o",
                 "%s/%s" % (out, s), "--corrections", "festival", "--strict"])
            for take in os.listdir("%s/norm/%s" % (out, s)):
                os.symlink(os.path.abspath("%s/%s/%s" % (out, s, take)),
                           os.path.join(learn, s + "." + take))
        for model in ("coart", "expr", "visemes"):
            run([b("facemo-learn"), "--quiet", model, learn, "-o",
                 "%s/models-%s/%s" % (out, speaker, model)])


def timed(fn, *args):
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.time()
    fn(*args)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return {"seconds": round(time.time() - t, 2),
            "cpu_seconds": round(after.ru_utime + after.ru_stime - before.ru_utime -
                                 before.ru_stime, 2)}


def main(argv):
    bin_dir, out_json, scratch = argv
    shutil.rmtree(scratch, ignore_errors=True)
    archive = os.path.join(scratch, "archive")
    sys.stderr.write("facemo bench: batch: generating the 48-take archive...\n")
    make_archive(bin_dir, archive)
    takes = sum(os.path.isfile(os.path.join(archive, s, t, "take.json"))
                for s in os.listdir(archive) for t in os.listdir(os.path.join(archive, s)))
    result = {"benchmark": "batch", "machine": machine(), "takes": takes, "runs": {}}

    def batch(out, cores, *extra):
        run([os.path.join(bin_dir, "facemo-batch"), archive, "-o", out, "--cores", str(cores),
             "--corrections", "festival"] + list(extra))

    sys.stderr.write("facemo bench: batch: the demo's serial loop...\n")
    result["runs"]["serial_loop"] = timed(serial_loop, bin_dir, archive,
                                          os.path.join(scratch, "serial"))
    for cores in (1, 2):
        sys.stderr.write("facemo bench: batch: facemo-batch --cores %d...\n" % cores)
        out = os.path.join(scratch, "batch-%d" % cores)
        result["runs"]["batch_%d_cores" % cores] = timed(batch, out, cores)
    out = os.path.join(scratch, "batch-2")
    result["runs"]["rerun_nothing_changed"] = timed(batch, out, 2)
    os.utime(os.path.join(archive, SESSIONS[1][0], "s008_happy", "take.c3d"))
    result["runs"]["rerun_one_take_touched"] = timed(batch, out, 2)
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    result["one_take_touched_processed"] = s["takes_processed_this_run"]
    for name in ("serial_loop", "batch_1_cores", "batch_2_cores"):
        r = result["runs"][name]
        r["takes_per_minute"] = round(60.0 * takes / r["seconds"], 1)
    result["peak_rss_mib_of_a_stage"] = round(
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, 1)
    with open(out_json, "w") as f:
        json.dump(result, f, indent=2)
    print("machine: %s" % result["machine"])
    print("%-36s %9s %9s %12s" % ("run (%d takes)" % takes, "seconds", "cpu s", "takes/min"))
    for name, r in result["runs"].items():
        print("%-36s %9.1f %9.1f %12s" % (name, r["seconds"], r["cpu_seconds"],
                                          r.get("takes_per_minute", "-")))
    print("after one take's C3D was touched the batch processed %d take(s)"
          % result["one_take_touched_processed"])
    shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main(sys.argv[1:])
