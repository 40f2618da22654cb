# Snakemake 7.21 profile for a SLURM cluster (its built-in --slurm executor: sbatch + sacct/squeue).
#   /usr/bin/snakemake --profile workflow/profiles/slurm --configfile config/paper.yaml
# Per-rule resources come from the rules (`runtime` in minutes, `mem_mb`; deform scales its runtime
# with N and strain via config `resources`), defaults below. Partition/account: edit or pass
# --default-resources slurm_partition=... slurm_account=...
slurm: true
jobs: 100
latency-wait: 60
rerun-incomplete: true
keep-going: true
printshellcmds: true
max-jobs-per-second: 5
default-resources:
  - mem_mb=1000
  - runtime=30
  - slurm_partition=debug
set-threads:
  - deform=1
  - compact=1
set-resources:
  - monte_carlo:runtime=120
  - percus_yevick:mem_mb=2000
