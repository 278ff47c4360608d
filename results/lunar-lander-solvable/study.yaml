domain: lunar-lander
name: lunar-lander-solvable
pooled: false
pool: pool.parquet
pool_sha256: 37c4a4d8aee183a08e56ac7dee2d1940625bd1ea2e2e9721edd2d4ccb7e696de
pool_command: python benchmarks/solvable_fuzz.py --pairs 1000 --workers 2 --seconds
  3600 --searches solvable --out-dir DIR (pifuzz fuzz --config lunar-lander --search
  solvable --solvable-by pifuzz_rllib.examples.heuristics:lunar_lander --workers 2
  --seed 0 --seconds 3600; the largest solvable pool the search built in one hour,
  146 pairs, at e24b1c8 on nearly quiet cores)
machine: 2 cores (AMD EPYC), 24 GiB, no GPU; two runs at a time, beside code work
  and single test files
verdicts:
- return_solved
- return
- outcome
intervals: 5
plan:
- folder: standard-seed0
  mode: standard
  seed: 0
  verdict: return_solved
- folder: guided-seed0
  mode: guided
  seed: 0
  verdict: return_solved
- folder: control-seed0
  mode: control
  seed: 0
  verdict: return_solved
- folder: standard-seed1
  mode: standard
  seed: 1
  verdict: return_solved
- folder: guided-seed1
  mode: guided
  seed: 1
  verdict: return_solved
- folder: control-seed1
  mode: control
  seed: 1
  verdict: return_solved
- folder: standard-seed2
  mode: standard
  seed: 2
  verdict: return_solved
- folder: guided-seed2
  mode: guided
  seed: 2
  verdict: return_solved
- folder: control-seed2
  mode: control
  seed: 2
  verdict: return_solved
runs:
- folder: standard-seed0
  command: pifuzz train --config lunar-lander --mode standard --seed 0 --verdict return_solved
    --pool pool.parquet --out standard-seed0 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1827.2
  load:
  - 1.08
  - 8.7
  segments: 1
- folder: guided-seed0
  command: pifuzz train --config lunar-lander --mode guided --seed 0 --verdict return_solved
    --pool pool.parquet --out guided-seed0 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1835.7
  load:
  - 1.08
  - 8.7
  segments: 1
- folder: standard-seed1
  command: pifuzz train --config lunar-lander --mode standard --seed 1 --verdict return_solved
    --pool pool.parquet --out standard-seed1 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1597.1
  load:
  - 3.57
  - 11.4
  segments: 1
- folder: control-seed0
  command: pifuzz train --config lunar-lander --mode control --seed 0 --verdict return_solved
    --pool pool.parquet --out control-seed0 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1608.8
  load:
  - 3.57
  - 11.4
  segments: 1
- folder: guided-seed1
  command: pifuzz train --config lunar-lander --mode guided --seed 1 --verdict return_solved
    --pool pool.parquet --out guided-seed1 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1327.7
  load:
  - 3.88
  - 10.32
  segments: 1
- folder: control-seed1
  command: pifuzz train --config lunar-lander --mode control --seed 1 --verdict return_solved
    --pool pool.parquet --out control-seed1 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1724.2
  load:
  - 3.84
  - 10.32
  segments: 1
- folder: standard-seed2
  command: pifuzz train --config lunar-lander --mode standard --seed 2 --verdict return_solved
    --pool pool.parquet --out standard-seed2 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1765.9
  load:
  - 4.29
  - 8.05
  segments: 1
- folder: guided-seed2
  command: pifuzz train --config lunar-lander --mode guided --seed 2 --verdict return_solved
    --pool pool.parquet --out guided-seed2 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 2028.8
  load:
  - 4.3
  - 8.05
  segments: 1
- folder: control-seed2
  command: pifuzz train --config lunar-lander --mode control --seed 2 --verdict return_solved
    --pool pool.parquet --out control-seed2 --quiet
  commit: c29fcb7
  date: '2026-12-25'
  wall_seconds: 1360.8
  load:
  - 2.09
  - 7.47
  segments: 1
