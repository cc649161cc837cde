"""The end of a batch run: what happened to every take, speaker and synthesis, and where the time
went (docs/formats/batch-summary.md). Called by the workflow's onsuccess and onerror handlers, so
that a run through `snakemake -s batch/Snakefile` directly ends with it too, and by facemo-batch.
"""

import json
import os
import sys

import archive as facemo_archive

TAKE_STAGES = ["sync", "clean", "normalize", "align"]
ROM_STAGES = ["clean", "normalize", "rom"]  # a ROM take: its speaker's calibration
MODELS = ["coart", "expr", "visemes"]


def _write_atomically(path, text):
    tmp = path + ".partial"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
    os.replace(tmp, path)


def write_plan(out, plan, synth, run_start):
    j = facemo_archive.plan_json(plan, synth)
    j["run_start_unix"] = round(run_start, 3)
    _write_atomically(os.path.join(out, "plan.json"), json.dumps(j, indent=1, sort_keys=True) + "\n")


def _status(out, stage, key):
    path = os.path.join(out, "status", stage, key + ".json")
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError):
        return None


def _stage_states(out, stages, key, run_start):
    """stage -> (state, record): ran (this run), failed, or None (no record of this run)."""
    states = {}
    for s in stages:
        r = _status(out, s, key)
        if r is None:
            states[s] = (None, None)
        elif r["exit"] != 0:
            states[s] = ("failed", r)
        else:
            states[s] = ("ran" if r["started_unix"] >= run_start else "earlier", r)
    return states


def collect(out, run_start=None):
    with open(os.path.join(out, "plan.json")) as f:
        plan = json.load(f)
    if run_start is None:
        run_start = plan.get("run_start_unix", 0)
    takes, timing = [], {}

    def account(stage, record):
        if record is None or record["started_unix"] < run_start:
            return
        t = timing.setdefault(stage, {"jobs": 0, "failed": 0, "seconds": 0.0, "max_seconds": 0.0,
                                      "max_rss_mb": 0.0})
        t["jobs"] += 1
        t["failed"] += record["exit"] != 0
        t["seconds"] += record["seconds"]
        t["max_seconds"] = max(t["max_seconds"], record["seconds"])
        t["max_rss_mb"] = max(t["max_rss_mb"], record["max_rss_mb"])

    failed_takes = {}
    for key, t in sorted(plan["takes"].items()):
        rom = t.get("rom", False)
        stages = (ROM_STAGES if rom else [s for s in TAKE_STAGES if s != "sync" or t["sync"]])
        states = _stage_states(out, stages, key, run_start)
        for s in stages:
            account(s, states[s][1])
        outputs = [os.path.join(out, "calibrations" if rom else "takes", key)]
        if t["sync"]:
            outputs.append(os.path.join(out, "takes", key + ".sync.json"))
        failed = [s for s in stages if states[s][0] == "failed"]
        done = all(os.path.exists(p) for p in outputs)
        entry = {"take": key, "speaker": t["speaker"], "expression": t["expression"]}
        if done and not failed:
            ran = [s for s in stages if states[s][0] == "ran"]
            entry.update(state="done", ran=ran)
        elif failed:
            r = states[failed[0]][1]
            entry.update(state="failed", stage=failed[0], reason=r["error"] or "exit %d" % r["exit"],
                         log="logs/%s/%s.log" % (failed[0], key))
            failed_takes[key] = entry
        else:
            entry.update(state="not run", reason="the run stopped before it")
        takes.append(entry)
    for key, why in sorted(plan["problems"].items()):
        takes.append({"take": key, "state": "failed", "stage": "scan", "reason": why})

    speakers = []
    for slug, s in sorted(plan["speakers"].items()):
        ref = _status(out, "reference", slug)
        account("reference", ref)
        entry = {"speaker": slug, "subject": s["subject"], "reference": s["reference"],
                 "takes": len(s["takes"]), "rom": s.get("rom"), "models": {}}
        waiting = [k for k in s["takes"] if k in failed_takes]
        for m in MODELS:
            r = _status(out, "learn", slug + "/" + m)
            account("learn " + m, r)
            path = os.path.join(out, "speakers", slug, "models", m)
            if os.path.exists(path) and not (r and r["exit"] != 0):
                state = {"state": "done"}
            elif r and r["exit"] != 0:
                state = {"state": "failed", "reason": r["error"] or "exit %d" % r["exit"],
                         "log": "logs/learn/%s/%s.log" % (slug, m)}
            elif waiting:
                state = {"state": "not run",
                         "reason": "waiting for %d failed take(s): %s (mend or --exclude them)"
                         % (len(waiting), ", ".join(waiting))}
            elif ref and ref["exit"] != 0:
                state = {"state": "not run", "reason": "the reference take failed: " + ref["error"]}
            else:
                state = {"state": "not run", "reason": "the run stopped before it"}
            entry["models"][m] = state
        speakers.append(entry)

    synth = []
    for item in plan.get("synth", []):
        r = _status(out, "synth", item["name"])
        account("synth", r)
        path = os.path.join(out, "synth", item["name"])
        if os.path.exists(path) and not (r and r["exit"] != 0):
            state = {"state": "done"}
        elif r and r["exit"] != 0:
            state = {"state": "failed", "reason": r["error"], "log": "logs/synth/%s.log" % item["name"]}
        else:
            state = {"state": "not run", "reason": "speaker %s has no models" % item["speaker"]}
        synth.append(dict(item, **state))

    retarget = []
    if plan.get("retarget_face"):
        for key, t in sorted(plan["takes"].items()):
            if t.get("rom"):
                continue
            r = _status(out, "retarget", key)
            account("retarget", r)
            path = os.path.join(out, "retarget", key)
            if os.path.exists(path) and not (r and r["exit"] != 0):
                state = {"state": "done"}
            elif r and r["exit"] != 0:
                state = {"state": "failed", "reason": r["error"] or "exit %d" % r["exit"],
                         "log": "logs/retarget/%s.log" % key}
            else:
                state = {"state": "not run", "reason": "the take did not get through (see above)"
                         if key in failed_takes else "the run stopped before it"}
            retarget.append(dict({"take": key}, **state))

    failures = (sum(t["state"] != "done" for t in takes)
                + sum(r["state"] != "done" for r in retarget)
                + sum(m["state"] != "done" for s in speakers for m in s["models"].values())
                + sum(s["state"] != "done" for s in synth))
    return {
        "format": "facemo-batch-summary",
        "version": 1,
        "archive_takes": len(takes),
        "takes_done": sum(t["state"] == "done" for t in takes),
        "takes_failed": sum(t["state"] == "failed" for t in takes),
        "takes_not_run": sum(t["state"] == "not run" for t in takes),
        "takes_processed_this_run": sum(t["state"] == "done" and bool(t["ran"]) for t in takes),
        "excluded": plan.get("excluded", []),
        "failures": failures,
        "takes": takes,
        "speakers": speakers,
        "synth": synth,
        "retarget_face": plan.get("retarget_face", ""),
        "retarget": retarget,
        "stages": timing,
    }


def markdown(s):
    lines = ["# facemo batch", "",
             "%d takes: %d done (%d processed in this run, the rest up to date), %d failed, %d not run."
             % (s["archive_takes"], s["takes_done"], s["takes_processed_this_run"], s["takes_failed"],
                s["takes_not_run"])]
    if s["excluded"]:
        lines.append("Excluded: %s." % ", ".join(s["excluded"]))
    bad = [t for t in s["takes"] if t["state"] != "done"]
    if bad:
        lines += ["", "| take | state | stage | reason |", "|---|---|---|---|"]
        for t in bad:
            lines.append("| %s | %s | %s | %s |" % (t["take"], t["state"], t.get("stage", "-"),
                                                    t["reason"].replace("|", "\\|")))
    lines += ["", "| speaker | takes | reference | " + " | ".join(MODELS) + " |",
              "|---|---|---|" + "---|" * len(MODELS)]
    notes = []
    for sp in s["speakers"]:
        cells = []
        for m in MODELS:
            st = sp["models"][m]
            cells.append(st["state"])
            if st["state"] != "done":
                notes.append("- %s %s: %s: %s" % (sp["speaker"], m, st["state"], st["reason"]))
        lines.append("| %s | %d | %s | %s |" % (sp["speaker"], sp["takes"], sp["reference"],
                                                " | ".join(cells)))
    lines += [""] + notes if notes else []
    if s["synth"]:
        lines += ["", "| synthesis | speaker | expression | state |", "|---|---|---|---|"]
        for it in s["synth"]:
            lines.append("| %s | %s | %s | %s%s |" % (it["name"], it["speaker"], it["expression"],
                         it["state"], "" if it["state"] == "done" else ": " + it["reason"]))
    if s.get("retarget"):
        done = sum(r["state"] == "done" for r in s["retarget"])
        lines += ["", "Takes onto %s (facemo-retarget): %d of %d done." % (
            s["retarget_face"], done, len(s["retarget"]))]
        for r in s["retarget"]:
            if r["state"] != "done":
                lines.append("- %s: %s: %s" % (r["take"], r["state"], r["reason"]))
    lines += ["", "Time by stage in this run (wall seconds of each job; memory is the peak of one job):",
              "", "| stage | jobs | failed | total s | mean s | max s | peak MB |",
              "|---|---|---|---|---|---|---|"]
    for stage, t in s["stages"].items():
        lines.append("| %s | %d | %d | %.1f | %.2f | %.2f | %.0f |" % (
            stage, t["jobs"], t["failed"], t["seconds"], t["seconds"] / max(1, t["jobs"]),
            t["max_seconds"], t["max_rss_mb"]))
    return "\n".join(lines) + "\n"


def report(out, run_start=None):
    """Writes OUT/summary.json and OUT/summary.md and prints the summary on stderr. Returns it."""
    s = collect(out, run_start)
    _write_atomically(os.path.join(out, "summary.json"), json.dumps(s, indent=1) + "\n")
    text = markdown(s)
    _write_atomically(os.path.join(out, "summary.md"), text)
    sys.stderr.write("\n" + text + "\nfacemo batch: %s in %s\n" % (
        "%d failure(s)" % s["failures"] if s["failures"] else "everything done",
        os.path.join(out, "summary.md")))
    return s


if __name__ == "__main__":
    sys.exit(1 if report(sys.argv[1])["failures"] else 0)
