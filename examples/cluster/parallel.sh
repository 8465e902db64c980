#!/bin/sh
# The same on one machine or over ssh hosts with GNU parallel: 8 shards, then the merge.
#   sh examples/cluster/parallel.sh /data/study
# A shard with a bad file exits 2 after writing the rest; the merge runs whatever the shards said.
parallel -j 8 kinanim analyze "$@" --filter auto --shard {}/8 --out shards/{} ::: 1 2 3 4 5 6 7 8
kinanim merge shards/* --out results
