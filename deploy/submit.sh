#!/usr/bin/env bash
# Submit a pifuzz command as a Ray job, shipping this checkout as the job's working dir:
#   deploy/submit.sh sweep --config lunar-lander --smoke --storage /shared/sweeps/lunar-smoke
# RAY_ADDRESS defaults to the local head of deploy/local-head.sh. Token authentication is on: the token is
# ~/.ray/auth_token or the file RAY_AUTH_TOKEN_PATH names (deploy/README.md says how to get it). The
# cluster's nodes need the project installed (pip install -e . on each node, or the image of deploy/Dockerfile).
set -euo pipefail
cd "$(dirname "$0")/.."
export RAY_AUTH_MODE="${RAY_AUTH_MODE:-token}"
exec ray job submit --address "${RAY_ADDRESS:-http://127.0.0.1:8265}" --working-dir . -- pifuzz "$@"
