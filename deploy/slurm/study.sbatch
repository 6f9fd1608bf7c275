#!/bin/bash
#SBATCH --job-name=upsps-study
#SBATCH --array=0-99
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
upsps-twin study --config study.toml --out out/shard-$SLURM_ARRAY_TASK_ID --jobs 4
# afterwards, once: upsps-twin study merge out/shard-* --out out/all && upsps-twin study report out/all
