#!/usr/bin/env bash
# Data-parallel `calica train` on Slurm: one task per node, srun starts them;
# each task's rank and the world size come from SLURM_PROCID / SLURM_NTASKS
# (calica reads them), rank 0's host is the rendezvous (MASTER_ADDR:PORT).
# The global batch (train.batch_size) is split across the ranks: the same
# model one process trains. --resume: a requeued or resubmitted job continues
# from OUT.run/checkpoint.pt (OUT on the shared file system).
#   sbatch deploy/slurm/train-ddp.sbatch            # edit the paths below
#   sbatch --nodes=8 deploy/slurm/train-ddp.sbatch
#SBATCH --job-name=calica-train
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --mem=32G
#SBATCH --time=12:00:00
#SBATCH --requeue
#SBATCH --output=calica-train-%j.log
set -euo pipefail
: "${CALICA:=calica}"
: "${CONFIG:=/shared/calica/calica-s-train.yaml}"   # train.threads = the cores of a task
: "${OUT:=/shared/calica/models/calica-s.safetensors}"
: "${TRAIN_ARGS:=}"                                 # e.g. --max-steps 10000
: "${SRUN:=srun}"
: "${MASTER_ADDR:=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)}"
: "${MASTER_PORT:=29500}"
export MASTER_ADDR MASTER_PORT
# shellcheck disable=SC2086  # TRAIN_ARGS is a list of flags
exec $SRUN "$CALICA" train --config "$CONFIG" --out "$OUT" --resume $TRAIN_ARGS
