domain: intersection
pool: pool.parquet
pool_sha256: 9830ac12ed93ac50576f36448d7ee54c6da1a84017f97c0ed3e2252494c39ec9
pool_command: pifuzz fuzz --config intersection --pairs 500 --seed 0 --workers 1 --out
  pool.parquet (63.5 s at 06f5cf1 on the batched simulator, beside a highway study
  run)
machine: 2 cores (AMD EPYC), 24 GiB, no GPU; two runs at a time, beside code work
  and single test files
verdicts:
- return
- return_solved
- outcome
intervals: 5
plan:
- folder: standard-seed0
  mode: standard
  seed: 0
  verdict: return
- folder: guided-seed0
  mode: guided
  seed: 0
  verdict: return
- folder: control-seed0
  mode: control
  seed: 0
  verdict: return
- folder: standard-seed1
  mode: standard
  seed: 1
  verdict: return
- folder: guided-seed1
  mode: guided
  seed: 1
  verdict: return
- folder: control-seed1
  mode: control
  seed: 1
  verdict: return
- folder: standard-seed2
  mode: standard
  seed: 2
  verdict: return
- folder: guided-seed2
  mode: guided
  seed: 2
  verdict: return
- folder: control-seed2
  mode: control
  seed: 2
  verdict: return
runs:
- folder: standard-seed0
  command: pifuzz train --config intersection --mode standard --seed 0 --verdict return
    --pool pool.parquet --out standard-seed0 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 660.3
  load:
  - 1.31
  - 4.66
  segments: 1
- folder: guided-seed0
  command: pifuzz train --config intersection --mode guided --seed 0 --verdict return
    --pool pool.parquet --out guided-seed0 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 664.0
  load:
  - 1.31
  - 4.66
  segments: 1
- folder: control-seed0
  command: pifuzz train --config intersection --mode control --seed 0 --verdict return
    --pool pool.parquet --out control-seed0 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 1575.8
  load:
  - 2.92
  - 9.98
  segments: 1
- folder: standard-seed1
  command: pifuzz train --config intersection --mode standard --seed 1 --verdict return
    --pool pool.parquet --out standard-seed1 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 1580.8
  load:
  - 2.92
  - 9.98
  segments: 1
- folder: guided-seed1
  command: pifuzz train --config intersection --mode guided --seed 1 --verdict return
    --pool pool.parquet --out guided-seed1 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 772.4
  load:
  - 2.56
  - 5.64
  segments: 1
- folder: control-seed1
  command: pifuzz train --config intersection --mode control --seed 1 --verdict return
    --pool pool.parquet --out control-seed1 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 778.8
  load:
  - 2.56
  - 5.64
  segments: 1
- folder: guided-seed2
  command: pifuzz train --config intersection --mode guided --seed 2 --verdict return
    --pool pool.parquet --out guided-seed2 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 762.4
  load:
  - 3.3
  - 4.74
  segments: 1
- folder: standard-seed2
  command: pifuzz train --config intersection --mode standard --seed 2 --verdict return
    --pool pool.parquet --out standard-seed2 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 778.6
  load:
  - 3.3
  - 4.92
  segments: 1
- folder: control-seed2
  command: pifuzz train --config intersection --mode control --seed 2 --verdict return
    --pool pool.parquet --out control-seed2 --quiet
  commit: 845780a
  date: '2026-12-24'
  wall_seconds: 624.0
  load:
  - 1.39
  - 4.92
  segments: 1
