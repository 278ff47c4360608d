#!/usr/bin/env bash
# Stop the Ray processes started by deploy/local-head.sh.
set -euo pipefail
ray stop
