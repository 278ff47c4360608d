domain: highway
pool: pool.parquet
pool_sha256: 3bd97afa12d6812e42295a455e37b959e5a013ecf23f05daa4eafa315837a2ef
pool_command: pifuzz fuzz --config highway --pairs 1000 --seed 0 --out pool.parquet
machine: 2 cores (AMD EPYC), 24 GiB, no GPU; one run at a time (--parallel 1), beside
  code work, single test files and the equality benchmark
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
  command: pifuzz train --config highway --mode standard --seed 0 --verdict return
    --pool pool.parquet --out standard-seed0 --quiet
  commit: '9442002'
  date: '2026-12-24'
  wall_seconds: 636.3
  load:
  - 1.33
  - 3.51
  segments: 1
- folder: guided-seed0
  command: pifuzz train --config highway --mode guided --seed 0 --verdict return --pool
    pool.parquet --out guided-seed0 --quiet
  commit: '9442002'
  date: '2026-12-24'
  wall_seconds: 846.6
  load:
  - 1.39
  - 6.86
  segments: 1
- folder: control-seed0
  command: pifuzz train --config highway --mode control --seed 0 --verdict return
    --pool pool.parquet --out control-seed0 --quiet
  commit: '9442002'
  date: '2026-12-25'
  wall_seconds: 600.2
  load:
  - 1.78
  - 3.56
  segments: 1
- folder: standard-seed1
  command: pifuzz train --config highway --mode standard --seed 1 --verdict return
    --pool pool.parquet --out standard-seed1 --quiet
  commit: '9442002'
  date: '2026-12-25'
  wall_seconds: 488.2
  load:
  - 1.53
  - 3.21
  segments: 1
- folder: guided-seed1
  command: pifuzz train --config highway --mode guided --seed 1 --verdict return --pool
    pool.parquet --out guided-seed1 --quiet
  commit: '9442002'
  date: '2026-12-25'
  wall_seconds: 586.2
  load:
  - 1.35
  - 4.51
  segments: 1
- folder: control-seed1
  command: pifuzz train --config highway --mode control --seed 1 --verdict return
    --pool pool.parquet --out control-seed1 --quiet
  commit: 9442002, 057af29
  date: '2026-12-25'
  wall_seconds: 839.4
  load:
  - 0.74
  - 7.87
  segments: 2
- folder: standard-seed2
  command: pifuzz train --config highway --mode standard --seed 2 --verdict return
    --pool pool.parquet --out standard-seed2 --quiet
  commit: 057af29
  date: '2026-12-25'
  wall_seconds: 606.2
  load:
  - 1.58
  - 3.76
  segments: 1
- folder: guided-seed2
  command: pifuzz train --config highway --mode guided --seed 2 --verdict return --pool
    pool.parquet --out guided-seed2 --quiet
  commit: 057af29
  date: '2026-12-25'
  wall_seconds: 568.2
  load:
  - 1.86
  - 3.84
  segments: 1
- folder: control-seed2
  command: pifuzz train --config highway --mode control --seed 2 --verdict return
    --pool pool.parquet --out control-seed2 --quiet
  commit: 057af29
  date: '2026-12-25'
  wall_seconds: 634.3
  load:
  - 1.47
  - 3.3
  segments: 1
