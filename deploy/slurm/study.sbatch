#!/bin/bash
# A sharded study as a Slurm array: task I runs shard I of the array's size (the study reads
# SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT), each with the CPUs it was given.
# Needs on every compute node: `upsps-twin` on PATH (e.g. `cargo install --path . --locked
# --root /shared/prefix` and that prefix's bin/ on PATH), and the submission directory (which
# holds study.toml, and receives out/) on a file system the nodes share.
#SBATCH --job-name=upsps-study
#SBATCH --array=0-99
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
upsps-twin study --config study.toml --out "out/shard-$SLURM_ARRAY_TASK_ID" --jobs "${SLURM_CPUS_PER_TASK:-1}"
# afterwards, once: upsps-twin study merge out/shard-* --out out/all && upsps-twin study report out/all
