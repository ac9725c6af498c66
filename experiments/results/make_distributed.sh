#!/usr/bin/env bash
# experiments/results/distributed.md: the MPI figures of docs/distributed.md (issue 19), on this machine.
#   experiments/results/make_distributed.sh OUT_MD
# Run it on an idle machine: every figure is a timing.
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT=${1:?usage: make_distributed.sh OUT_MD}
TDDM=build/tddm
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
MPI="mpirun -np 2 --bind-to none"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
{
  echo "# Distributed training and evaluation, measured (issue 19)"
  echo
  echo "Made by \`experiments/results/make_distributed.sh $OUT\` on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //'), $(nproc) cores, Open MPI $(mpirun --version | head -1 | awk '{print $NF}'). Commands and their output, verbatim."
  for cfg in small paper; do
    batch=$([ "$cfg" = small ] && echo 64 || echo 32)
    echo
    echo "## Training step, $cfg config, batch $batch, 2 shards: 1 rank x 2 threads against 2 ranks x 1 thread"
    echo
    echo '```'
    echo "\$ $TDDM bench model --config configs/model/$cfg.json --batch $batch --shards 2 --threads 2"
    $TDDM bench model --config configs/model/$cfg.json --batch $batch --shards 2 --threads 2
    echo "\$ $MPI $TDDM bench model --config configs/model/$cfg.json --batch $batch --shards 2 --threads 1"
    $MPI $TDDM bench model --config configs/model/$cfg.json --batch $batch --shards 2 --threads 1
    echo '```'
  done
  paper_sps=$($TDDM bench model --config configs/model/paper.json --batch 32 --shards 2 --threads 2 --json | tail -1 |
              sed 's/.*"samples_per_s": \([0-9.]*\).*/\1/')
  for btl in default tcp; do
    echo
    echo "## Gradient exchange against message size, 2 ranks, $btl transport"
    echo
    echo '```'
    if [ "$btl" = tcp ]; then export OMPI_MCA_btl=self,tcp; fi
    echo "\$ ${OMPI_MCA_btl:+OMPI_MCA_btl=$OMPI_MCA_btl }$MPI $TDDM bench comm --paper-config configs/model/paper.json --paper-samples-per-s $paper_sps"
    $MPI $TDDM bench comm --paper-config configs/model/paper.json --paper-samples-per-s "$paper_sps"
    echo '```'
  done
} > "$tmp/out.md"
mv "$tmp/out.md" "$OUT"
echo "wrote $OUT"
