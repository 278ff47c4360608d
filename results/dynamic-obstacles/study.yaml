domain: dynamic-obstacles
pool: pool.parquet
pool_sha256: 9dd12e3fb3aa09675c9864cc7e050480fa7e8fc96f26aec0f4aeedd9e611d061
pool_command: pifuzz fuzz --config dynamic-obstacles --pairs 500 --seed 0 --out pool.parquet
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
- folder: standard-seed3
  mode: standard
  seed: 3
  verdict: return
- folder: guided-seed3
  mode: guided
  seed: 3
  verdict: return
- folder: control-seed3
  mode: control
  seed: 3
  verdict: return
- folder: standard-seed4
  mode: standard
  seed: 4
  verdict: return
- folder: guided-seed4
  mode: guided
  seed: 4
  verdict: return
- folder: control-seed4
  mode: control
  seed: 4
  verdict: return
- folder: standard-seed5
  mode: standard
  seed: 5
  verdict: return
- folder: guided-seed5
  mode: guided
  seed: 5
  verdict: return
- folder: control-seed5
  mode: control
  seed: 5
  verdict: return
- folder: standard-seed6
  mode: standard
  seed: 6
  verdict: return
- folder: guided-seed6
  mode: guided
  seed: 6
  verdict: return
- folder: control-seed6
  mode: control
  seed: 6
  verdict: return
- folder: standard-seed7
  mode: standard
  seed: 7
  verdict: return
- folder: guided-seed7
  mode: guided
  seed: 7
  verdict: return
- folder: control-seed7
  mode: control
  seed: 7
  verdict: return
- folder: standard-seed8
  mode: standard
  seed: 8
  verdict: return
- folder: guided-seed8
  mode: guided
  seed: 8
  verdict: return
- folder: control-seed8
  mode: control
  seed: 8
  verdict: return
- folder: standard-seed9
  mode: standard
  seed: 9
  verdict: return
- folder: guided-seed9
  mode: guided
  seed: 9
  verdict: return
- folder: control-seed9
  mode: control
  seed: 9
  verdict: return
runs:
- folder: standard-seed0
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 0 --verdict
    return --pool pool.parquet --out standard-seed0 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 881.2
  load:
  - 5.77
  - 27.19
  segments: 1
- folder: guided-seed0
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 0 --verdict
    return --pool pool.parquet --out guided-seed0 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 886.3
  load:
  - 5.77
  - 27.19
  segments: 1
- folder: standard-seed1
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 1 --verdict
    return --pool pool.parquet --out standard-seed1 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 943.3
  load:
  - 15.5
  - 32.19
  segments: 1
- folder: control-seed0
  command: pifuzz train --config dynamic-obstacles --mode control --seed 0 --verdict
    return --pool pool.parquet --out control-seed0 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 1006.9
  load:
  - 13.57
  - 32.19
  segments: 1
- folder: guided-seed1
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 1 --verdict
    return --pool pool.parquet --out guided-seed1 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 1020.9
  load:
  - 12.12
  - 42.0
  segments: 1
- folder: control-seed1
  command: pifuzz train --config dynamic-obstacles --mode control --seed 1 --verdict
    return --pool pool.parquet --out control-seed1 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 1020.2
  load:
  - 11.67
  - 42.0
  segments: 1
- folder: standard-seed2
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 2 --verdict
    return --pool pool.parquet --out standard-seed2 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 336.9
  load:
  - 6.54
  - 19.86
  segments: 1
- folder: guided-seed2
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 2 --verdict
    return --pool pool.parquet --out guided-seed2 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 318.0
  load:
  - 5.68
  - 12.92
  segments: 1
- folder: control-seed2
  command: pifuzz train --config dynamic-obstacles --mode control --seed 2 --verdict
    return --pool pool.parquet --out control-seed2 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 181.0
  load:
  - 2.49
  - 6.54
  segments: 1
- folder: guided-seed3
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 3 --verdict
    return --pool pool.parquet --out guided-seed3 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 739.1
  load:
  - 3.84
  - 13.18
  segments: 1
- folder: standard-seed3
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 3 --verdict
    return --pool pool.parquet --out standard-seed3 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 756.2
  load:
  - 3.84
  - 13.18
  segments: 1
- folder: control-seed3
  command: pifuzz train --config dynamic-obstacles --mode control --seed 3 --verdict
    return --pool pool.parquet --out control-seed3 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 518.3
  load:
  - 5.92
  - 11.35
  segments: 1
- folder: standard-seed4
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 4 --verdict
    return --pool pool.parquet --out standard-seed4 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 1129.4
  load:
  - 5.92
  - 11.37
  segments: 1
- folder: guided-seed4
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 4 --verdict
    return --pool pool.parquet --out guided-seed4 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 863.3
  load:
  - 3.23
  - 10.43
  segments: 1
- folder: standard-seed5
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 5 --verdict
    return --pool pool.parquet --out standard-seed5 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 210.1
  load:
  - 3.13
  - 4.33
  segments: 1
- folder: control-seed4
  command: pifuzz train --config dynamic-obstacles --mode control --seed 4 --verdict
    return --pool pool.parquet --out control-seed4 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 510.8
  load:
  - 2.92
  - 8.16
  segments: 1
- folder: guided-seed5
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 5 --verdict
    return --pool pool.parquet --out guided-seed5 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 206.4
  load:
  - 2.92
  - 4.12
  segments: 1
- folder: control-seed5
  command: pifuzz train --config dynamic-obstacles --mode control --seed 5 --verdict
    return --pool pool.parquet --out control-seed5 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 263.8
  load:
  - 3.04
  - 6.22
  segments: 1
- folder: standard-seed6
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 6 --verdict
    return --pool pool.parquet --out standard-seed6 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 440.2
  load:
  - 3.93
  - 6.29
  segments: 1
- folder: guided-seed6
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 6 --verdict
    return --pool pool.parquet --out guided-seed6 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 353.0
  load:
  - 3.81
  - 5.73
  segments: 1
- folder: control-seed6
  command: pifuzz train --config dynamic-obstacles --mode control --seed 6 --verdict
    return --pool pool.parquet --out control-seed6 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 333.2
  load:
  - 3.7
  - 5.59
  segments: 1
- folder: standard-seed7
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 7 --verdict
    return --pool pool.parquet --out standard-seed7 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 336.7
  load:
  - 3.64
  - 5.59
  segments: 1
- folder: guided-seed7
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 7 --verdict
    return --pool pool.parquet --out guided-seed7 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 255.8
  load:
  - 3.85
  - 5.24
  segments: 1
- folder: control-seed7
  command: pifuzz train --config dynamic-obstacles --mode control --seed 7 --verdict
    return --pool pool.parquet --out control-seed7 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 298.6
  load:
  - 3.75
  - 5.24
  segments: 1
- folder: standard-seed8
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 8 --verdict
    return --pool pool.parquet --out standard-seed8 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 419.5
  load:
  - 3.79
  - 5.52
  segments: 1
- folder: guided-seed8
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 8 --verdict
    return --pool pool.parquet --out guided-seed8 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 346.6
  load:
  - 3.73
  - 5.24
  segments: 1
- folder: control-seed8
  command: pifuzz train --config dynamic-obstacles --mode control --seed 8 --verdict
    return --pool pool.parquet --out control-seed8 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 263.7
  load:
  - 3.61
  - 4.91
  segments: 1
- folder: standard-seed9
  command: pifuzz train --config dynamic-obstacles --mode standard --seed 9 --verdict
    return --pool pool.parquet --out standard-seed9 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 345.1
  load:
  - 3.61
  - 5.03
  segments: 1
- folder: guided-seed9
  command: pifuzz train --config dynamic-obstacles --mode guided --seed 9 --verdict
    return --pool pool.parquet --out guided-seed9 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 373.1
  load:
  - 3.19
  - 5.11
  segments: 1
- folder: control-seed9
  command: pifuzz train --config dynamic-obstacles --mode control --seed 9 --verdict
    return --pool pool.parquet --out control-seed9 --quiet
  commit: 08cf271
  date: '2026-12-25'
  wall_seconds: 361.8
  load:
  - 2.22
  - 4.44
  segments: 1
