domain: goto-object
pool: pool.parquet
pool_sha256: 2fd9558ddea2ac67436d5a366eb50c775bb2d86a6e6726011bbd920ebe055004
pool_command: pifuzz fuzz --config goto-object --pairs 500 --seed 0 --out pool.parquet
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
- folder: guided-seed0
  command: pifuzz train --config goto-object --mode guided --seed 0 --verdict return
    --pool pool.parquet --out guided-seed0 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 663.1
  load:
  - 2.34
  - 8.26
  segments: 1
- folder: standard-seed0
  command: pifuzz train --config goto-object --mode standard --seed 0 --verdict return
    --pool pool.parquet --out standard-seed0 --quiet
  commit: 959604d
  date: '2026-12-18'
  wall_seconds: 671.5
  load:
  - 2.34
  - 8.26
  segments: 1
- folder: control-seed0
  command: pifuzz train --config goto-object --mode control --seed 0 --verdict return
    --pool pool.parquet --out control-seed0 --quiet
  commit: 757fe21
  date: '2026-12-18'
  wall_seconds: 643.0
  load:
  - 0.35
  - 7.92
  segments: 1
- folder: standard-seed1
  command: pifuzz train --config goto-object --mode standard --seed 1 --verdict return
    --pool pool.parquet --out standard-seed1 --quiet
  commit: 757fe21
  date: '2026-12-18'
  wall_seconds: 647.2
  load:
  - 0.35
  - 7.92
  segments: 1
- folder: control-seed1
  command: pifuzz train --config goto-object --mode control --seed 1 --verdict return
    --pool pool.parquet --out control-seed1 --quiet
  commit: 4e24637
  date: '2026-12-18'
  wall_seconds: 854.8
  load:
  - 0.75
  - 21.94
  segments: 1
- folder: guided-seed1
  command: pifuzz train --config goto-object --mode guided --seed 1 --verdict return
    --pool pool.parquet --out guided-seed1 --quiet
  commit: 4e24637
  date: '2026-12-18'
  wall_seconds: 911.9
  load:
  - 0.75
  - 21.94
  segments: 1
- folder: standard-seed2
  command: pifuzz train --config goto-object --mode standard --seed 2 --verdict return
    --pool pool.parquet --out standard-seed2 --quiet
  commit: 4e24637
  date: '2026-12-18'
  wall_seconds: 1469.5
  load:
  - 16.51
  - 37.41
  segments: 1
- folder: guided-seed2
  command: pifuzz train --config goto-object --mode guided --seed 2 --verdict return
    --pool pool.parquet --out guided-seed2 --quiet
  commit: 4e24637
  date: '2026-12-18'
  wall_seconds: 1454.4
  load:
  - 16.53
  - 37.41
  segments: 1
- folder: control-seed2
  command: pifuzz train --config goto-object --mode control --seed 2 --verdict return
    --pool pool.parquet --out control-seed2 --quiet
  commit: 4e24637
  date: '2026-12-18'
  wall_seconds: 599.2
  load:
  - 3.31
  - 22.83
  segments: 1
- folder: standard-seed3
  command: pifuzz train --config goto-object --mode standard --seed 3 --verdict return
    --pool pool.parquet --out standard-seed3 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 2094.6
  load:
  - 0.83
  - 26.61
  segments: 1
- folder: guided-seed3
  command: pifuzz train --config goto-object --mode guided --seed 3 --verdict return
    --pool pool.parquet --out guided-seed3 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 2138.6
  load:
  - 0.83
  - 26.61
  segments: 1
- folder: control-seed3
  command: pifuzz train --config goto-object --mode control --seed 3 --verdict return
    --pool pool.parquet --out control-seed3 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 2639.6
  load:
  - 9.97
  - 27.6
  segments: 1
- folder: standard-seed4
  command: pifuzz train --config goto-object --mode standard --seed 4 --verdict return
    --pool pool.parquet --out standard-seed4 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 2618.8
  load:
  - 8.7
  - 27.79
  segments: 1
- folder: guided-seed4
  command: pifuzz train --config goto-object --mode guided --seed 4 --verdict return
    --pool pool.parquet --out guided-seed4 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 1548.0
  load:
  - 6.14
  - 16.08
  segments: 1
- folder: control-seed4
  command: pifuzz train --config goto-object --mode control --seed 4 --verdict return
    --pool pool.parquet --out control-seed4 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 1537.4
  load:
  - 6.13
  - 16.82
  segments: 1
- folder: standard-seed5
  command: pifuzz train --config goto-object --mode standard --seed 5 --verdict return
    --pool pool.parquet --out standard-seed5 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 654.5
  load:
  - 4.33
  - 8.08
  segments: 1
- folder: guided-seed5
  command: pifuzz train --config goto-object --mode guided --seed 5 --verdict return
    --pool pool.parquet --out guided-seed5 --quiet
  commit: 86abefa
  date: '2026-12-22'
  wall_seconds: 658.6
  load:
  - 4.33
  - 8.08
  segments: 1
- folder: control-seed5
  command: pifuzz train --config goto-object --mode control --seed 5 --verdict return
    --pool pool.parquet --out control-seed5 --quiet
  commit: 3cc0b7b
  date: '2026-12-25'
  wall_seconds: 680.5
  load:
  - 0.95
  - 7.9
  segments: 1
- folder: standard-seed6
  command: pifuzz train --config goto-object --mode standard --seed 6 --verdict return
    --pool pool.parquet --out standard-seed6 --quiet
  commit: 3cc0b7b
  date: '2026-12-25'
  wall_seconds: 689.2
  load:
  - 0.95
  - 7.9
  segments: 1
- folder: guided-seed6
  command: pifuzz train --config goto-object --mode guided --seed 6 --verdict return
    --pool pool.parquet --out guided-seed6 --quiet
  commit: d8af443
  date: '2026-12-25'
  wall_seconds: 666.5
  load:
  - 2.13
  - 7.92
  segments: 1
- folder: control-seed6
  command: pifuzz train --config goto-object --mode control --seed 6 --verdict return
    --pool pool.parquet --out control-seed6 --quiet
  commit: d8af443
  date: '2026-12-25'
  wall_seconds: 673.5
  load:
  - 2.13
  - 7.92
  segments: 1
- folder: guided-seed7
  command: pifuzz train --config goto-object --mode guided --seed 7 --verdict return
    --pool pool.parquet --out guided-seed7 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 1153.6
  load:
  - 0.53
  - 15.01
  segments: 1
- folder: standard-seed7
  command: pifuzz train --config goto-object --mode standard --seed 7 --verdict return
    --pool pool.parquet --out standard-seed7 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 1167.2
  load:
  - 0.53
  - 15.01
  segments: 1
- folder: control-seed7
  command: pifuzz train --config goto-object --mode control --seed 7 --verdict return
    --pool pool.parquet --out control-seed7 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 1125.6
  load:
  - 6.02
  - 11.72
  segments: 1
- folder: standard-seed8
  command: pifuzz train --config goto-object --mode standard --seed 8 --verdict return
    --pool pool.parquet --out standard-seed8 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 1116.0
  load:
  - 5.78
  - 11.82
  segments: 1
- folder: control-seed8
  command: pifuzz train --config goto-object --mode control --seed 8 --verdict return
    --pool pool.parquet --out control-seed8 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 672.5
  load:
  - 5.51
  - 8.57
  segments: 1
- folder: guided-seed8
  command: pifuzz train --config goto-object --mode guided --seed 8 --verdict return
    --pool pool.parquet --out guided-seed8 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 683.6
  load:
  - 5.51
  - 8.57
  segments: 1
- folder: standard-seed9
  command: pifuzz train --config goto-object --mode standard --seed 9 --verdict return
    --pool pool.parquet --out standard-seed9 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 635.8
  load:
  - 5.12
  - 7.44
  segments: 1
- folder: guided-seed9
  command: pifuzz train --config goto-object --mode guided --seed 9 --verdict return
    --pool pool.parquet --out guided-seed9 --quiet
  commit: 86adcdf
  date: '2026-12-25'
  wall_seconds: 640.8
  load:
  - 5.04
  - 7.83
  segments: 1
