#!/usr/bin/env bash
# Stop the head that deploy/local-head.sh started, and only it: its processes are those that name its own
# temp dir, and their children (`ray stop` would stop every Ray on the machine).
set -euo pipefail
exec python -m pifuzz_rllib.distributed.loopback stop --record "${HEAD_RECORD:-$HOME/.pifuzz/local-head.json}"
