#!/usr/bin/env bash
# Start a Ray head on this machine's loopback, with its dashboard and job server and token authentication;
# stop it with deploy/stop-head.sh, which ends this head's processes and no other Ray's.
#   NUM_CPUS        CPUs the head offers (default: all cores)
#   RAY_PORT        its GCS port, for `pifuzz ... --address 127.0.0.1:RAY_PORT` (default 6379)
#   DASHBOARD_PORT  its dashboard and job server, for deploy/submit.sh (default 8265)
#   HEAD_RECORD     where the head is recorded for stop-head.sh (default ~/.pifuzz/local-head.json)
# The token is ~/.ray/auth_token (created if missing), or the file RAY_AUTH_TOKEN_PATH names; every client
# of this head needs it: run jobs through deploy/submit.sh, or export RAY_AUTH_MODE=token.
set -euo pipefail
export RAY_AUTH_MODE=token
ray get-auth-token --generate >/dev/null
exec python -m pifuzz_rllib.distributed.loopback head --record "${HEAD_RECORD:-$HOME/.pifuzz/local-head.json}" \
  ${NUM_CPUS:+--num-cpus "$NUM_CPUS"} --port "${RAY_PORT:-6379}" --dashboard-port "${DASHBOARD_PORT:-8265}"
