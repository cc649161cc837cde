# facemo batch on this machine's cores (docs/batch.md). facemo-batch adds --cores.
keep-going: true
rerun-incomplete: true
printshellcmds: false
