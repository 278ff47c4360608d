#!/usr/bin/env bash
# Start a single-node Ray head on this machine's loopback only (stop it with deploy/stop-head.sh).
set -euo pipefail
ray start --head --node-ip-address=127.0.0.1 --num-cpus="${NUM_CPUS:-$(nproc)}" \
  --dashboard-host=127.0.0.1 --disable-usage-stats
