#!/usr/bin/env bash
# Run (or resume) every planned run of the committed studies, two at a time, committing each finished run.
# Stop it at any moment; start it again to go on. `pifuzz study status results/<domain>/study.yaml` shows
# what remains. Runs train in runs/study/<domain>/ (not committed).
set -euo pipefail
cd "$(dirname "$0")/.."
for s in dynamic-obstacles goto-object; do
  pifuzz study run "results/$s/study.yaml" --parallel 2 --commit
done
lunar=results/lunar-lander
if [ ! -f "$lunar/lunar-guard.parquet" ]; then  # the pool of lunar-lander/study.yaml (its pool_command)
  tmp=$(mktemp -d)
  pifuzz fuzz --config lunar-lander --pairs 200 --seed 0 --workers 2 --out "$tmp/lunar-200.parquet" --quiet
  pifuzz pool filter "$tmp/lunar-200.parquet" --guard --out "$tmp/lunar-guard.parquet"
  mv "$tmp/lunar-guard.parquet" "$lunar/lunar-guard.parquet"  # study run checks its SHA-256
fi
pifuzz study run "$lunar/study.yaml" --parallel 2 --commit
