# Snakemake 7.21 profile for a SLURM cluster: the built-in `--slurm` executor (one `sbatch` per
# job; status via sacct, or `scontrol show job` where there is no accounting database).
#   /usr/bin/snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# docs/slurm.md explains every entry, where the logs go, and how this profile is tested for real
# (tests/slurm: a single-node slurmctld + slurmd on 127.0.0.1).
#
# Resources per job, as sbatch sees them:
#   --cpus-per-task = the rule's threads (compact/deform: config `tool_threads`, default 1)
#   -t (minutes)    = the rule's `runtime` (deform: 10 + 3 * increments * resources.
#                     deform_increment_seconds_n48 * (N/48)^2 / 60 from the config; compact:
#                     10 + N/20, compact_jammed 10 + N/5; others fixed), else 30
#   --mem (MB)      = `mem_mb` below (set-resources per rule, else default-resources)
#   -p / -A         = `slurm_partition` / `slurm_account` if given, else the cluster's default
#                     partition (sinfo's `*`) and the account sacct guesses (or none)
# Site settings without editing this file (CLI values replace the whole list, so repeat them):
#   --default-resources mem_mb=1000 runtime=30 slurm_partition=PART slurm_account=ACC
slurm: true
jobs: 100                         # jobs queued/running at once
max-jobs-per-second: 5            # sbatch rate
max-status-checks-per-second: 1   # job status polls/s; Snakemake 7.21 turns any value > 1 into 0.03 (33 s)
latency-wait: 60                  # shared file systems: wait for outputs to appear on the submit host
rerun-incomplete: true
keep-going: true                  # one failed realization does not stop the other ensembles
printshellcmds: true
default-resources:
  - mem_mb=1000
  - runtime=30
set-resources:
  # tools whose memory grows with N (the `large` profile goes to N = 20000 per cell)
  - compact:mem_mb=2000
  - deform:mem_mb=2000
  - conduct_run:mem_mb=2000
  # Python steps: PY's numerical inverse and the mechanics aggregation hold whole grids
  - percus_yevick:mem_mb=2000
  - aggregate_mechanics:mem_mb=2000
  # the hard-disk Monte Carlo reference (paper sweeps) is the longest Python step
  - monte_carlo:runtime=120
