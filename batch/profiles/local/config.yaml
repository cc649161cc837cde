# facemo batch on this machine's cores (docs/batch.md). facemo-batch adds --cores.
keep-going: true
# Jobs are alike and small: the greedy choice of the next jobs, not an ILP solve a round.
scheduler: greedy
rerun-incomplete: true
printshellcmds: false
