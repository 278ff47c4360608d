#!/usr/bin/env bash
# Submit a pifuzz command as a Ray job, shipping this checkout as the job's working dir:
#   deploy/submit.sh fuzz --config configs/lunar-lander.yaml --pairs 200 --out lunar-pool.parquet
# RAY_ADDRESS defaults to the local head of deploy/local-head.sh. The cluster's nodes need the
# project's dependencies installed (pip install -e . on each node, or a cluster image with them).
set -euo pipefail
cd "$(dirname "$0")/.."
exec ray job submit --address "${RAY_ADDRESS:-http://127.0.0.1:8265}" --working-dir . \
  -- python -m pifuzz_rllib.cli "$@"
