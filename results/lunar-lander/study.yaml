domain: lunar-lander
pool: lunar-guard.parquet
pool_sha256: aaa67a214e8a7062d9d52710db1d607b21ae3660751ededf935dcb90b91b09aa
pool_command: pifuzz fuzz --config lunar-lander --pairs 200 --seed 0 --workers 2 --out
  lunar-200.parquet && pifuzz pool filter lunar-200.parquet --guard --out lunar-guard.parquet
machine: 2 cores (AMD EPYC), 24 GiB, no GPU; shared by two or three training runs
  at a time and test suites
verdicts:
- return
- return_solved
- outcome
intervals: 5
plan:
- folder: standard-seed0
  mode: standard
  seed: 0
  verdict: return_solved
- folder: standard-seed1
  mode: standard
  seed: 1
  verdict: return_solved
- folder: standard-seed2
  mode: standard
  seed: 2
  verdict: return_solved
- folder: guided-return-seed0
  mode: guided
  seed: 0
  verdict: return
- folder: guided-return-seed1
  mode: guided
  seed: 1
  verdict: return
- folder: guided-return-seed2
  mode: guided
  seed: 2
  verdict: return
- folder: control-return-seed0
  mode: control
  seed: 0
  verdict: return
- folder: control-return-seed1
  mode: control
  seed: 1
  verdict: return
- folder: control-return-seed2
  mode: control
  seed: 2
  verdict: return
runs:
- folder: guided-return-seed0
  command: pifuzz train --config lunar-lander --mode guided --seed 0 --verdict return
    --pool lunar-guard.parquet --out lunar/guided-return-seed0 --quiet
  commit: 654c8af
  date: '2026-12-17'
  wall_seconds: 4601.0
  reproductions:
  - commit: 7a7bc88
    date: '2026-12-25'
    wall_seconds: 1255.3
    equal: true
- folder: standard-seed0
  command: pifuzz train --config lunar-lander --mode standard --seed 0 --verdict return_solved
    --pool lunar-guard.parquet --out lunar/standard-seed0 --quiet
  commit: 654c8af
  date: '2026-12-17'
  wall_seconds: 2260.0
  reproductions:
  - commit: 7a7bc88
    date: '2026-12-25'
    wall_seconds: 1208.3
    equal: true
- folder: standard-seed1
  command: pifuzz train --config lunar-lander --mode standard --seed 1 --verdict return_solved
    --pool lunar-guard.parquet --out lunar/standard-seed1 --quiet
  commit: 654c8af
  date: '2026-12-17'
  wall_seconds: 4591.0
  reproductions:
  - commit: 7a7bc88
    date: '2026-12-25'
    wall_seconds: 1200.7
    equal: true
- folder: standard-seed2
  command: pifuzz train --config lunar-lander --mode standard --seed 2 --verdict return_solved
    --pool lunar-guard.parquet --out lunar/standard-seed2 --quiet
  commit: 654c8af
  date: '2026-12-17'
  wall_seconds: 4621.0
  reproductions:
  - commit: 7a7bc88
    date: '2026-12-25'
    wall_seconds: 1213.9
    equal: true
- folder: guided-return-seed1
  command: pifuzz train --config lunar-lander --mode guided --seed 1 --verdict return
    --pool lunar-guard.parquet --out guided-return-seed1 --quiet
  commit: 2fb69ef-dirty, 6c7c434
  date: '2026-12-18'
  wall_seconds: 2001.8
  load:
  - 0.39
  - 15.54
  segments: 2
- folder: guided-return-seed2
  command: pifuzz train --config lunar-lander --mode guided --seed 2 --verdict return
    --pool lunar-guard.parquet --out guided-return-seed2 --quiet
  commit: 2fb69ef-dirty, 6c7c434
  date: '2026-12-18'
  wall_seconds: 2471.3
  load:
  - 0.44
  - 15.54
  segments: 2
- folder: control-return-seed0
  command: pifuzz train --config lunar-lander --mode control --seed 0 --verdict return
    --pool lunar-guard.parquet --out control-return-seed0 --quiet
  commit: 6c7c434
  date: '2026-12-18'
  wall_seconds: 1834.1
  load:
  - 2.21
  - 13.79
  segments: 1
- folder: control-return-seed1
  command: pifuzz train --config lunar-lander --mode control --seed 1 --verdict return
    --pool lunar-guard.parquet --out control-return-seed1 --quiet
  commit: 6c7c434
  date: '2026-12-18'
  wall_seconds: 1725.1
  load:
  - 4.57
  - 8.73
  segments: 1
- folder: control-return-seed2
  command: pifuzz train --config lunar-lander --mode control --seed 2 --verdict return
    --pool lunar-guard.parquet --out control-return-seed2 --quiet
  commit: 6c7c434
  date: '2026-12-18'
  wall_seconds: 1015.6
  load:
  - 2.7
  - 8.19
  segments: 1
