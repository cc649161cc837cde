# facemo batch as Slurm jobs (docs/batch.md): every job of the workflow is one sbatch job with the
# threads and memory its rule states. Needs a file system shared by the submitting machine and the
# nodes (the archive, OUT and the facemo executables at the same paths) and sbatch/scontrol on PATH
# (SLURM_CONF in the environment when the cluster's configuration is not in /etc/slurm).
cluster: >-
  sbatch --parsable --job-name=facemo-{rule} --cpus-per-task={threads}
  --mem={resources.mem_mb} --output=logs/slurm/{rule}-%j.out
cluster-status: status.py
cluster-cancel: scancel
jobs: 64
max-jobs-per-second: 20
max-status-checks-per-second: 5
latency-wait: 30
keep-going: true
# Jobs are alike and small: the greedy choice of the next jobs, not an ILP solve a round.
scheduler: greedy
rerun-incomplete: true
default-resources:
  - mem_mb=1000
