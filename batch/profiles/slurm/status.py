#!/usr/bin/python3
"""Snakemake's cluster-status command for Slurm: status.py JOBID prints running, success or failed.

Asks scontrol (the controller knows a job until MinJobAge after it ends, 300 s by default) and,
for a job it has forgotten, sacct (which needs Slurm's accounting database). A job neither knows is
reported failed, so that Snakemake never waits forever on it.
"""
import subprocess
import sys

RUNNING = {"PENDING", "CONFIGURING", "RUNNING", "COMPLETING", "SUSPENDED", "RESIZING",
           "REQUEUED", "REQUEUE_HOLD", "REQUEUE_FED", "SIGNALING", "STAGE_OUT", "STOPPED"}


def state_of(job):
    r = subprocess.run(["scontrol", "show", "job", "-o", job], capture_output=True, text=True)
    if r.returncode == 0:
        for field in r.stdout.split():
            if field.startswith("JobState="):
                return field.split("=", 1)[1]
    r = subprocess.run(["sacct", "-X", "-n", "-P", "-j", job, "-o", "State"], capture_output=True,
                       text=True)
    if r.returncode == 0 and r.stdout.strip():
        return r.stdout.split()[0].split()[0]
    return "UNKNOWN"


state = state_of(sys.argv[1])
print("success" if state == "COMPLETED" else "running" if state in RUNNING else "failed")
