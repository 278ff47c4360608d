domain: bipedal
pool: pool.parquet
pool_sha256: 843815095bd808258811428febbd876ccd38dc2e54dff0a87ccdc19f1392c09e
pool_command: pifuzz fuzz --config bipedal --workers 2 --seconds 1800 --seed 0 --out pool.parquet (487 pairs of the 1,000 asked for, in 1,807 s, at 5493851 on 2 cores, 2026-12-25, beside light code work)
machine: 2 cores (AMD EPYC), 24 GiB, no GPU; two runs at a time, beside code work and single test files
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
  options: [--test-frequency, "0.1"]
- folder: guided-seed0
  mode: guided
  seed: 0
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: control-seed0
  mode: control
  seed: 0
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: standard-seed1
  mode: standard
  seed: 1
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: guided-seed1
  mode: guided
  seed: 1
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: control-seed1
  mode: control
  seed: 1
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: standard-seed2
  mode: standard
  seed: 2
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: guided-seed2
  mode: guided
  seed: 2
  verdict: return
  options: [--test-frequency, "0.1"]
- folder: control-seed2
  mode: control
  seed: 2
  verdict: return
  options: [--test-frequency, "0.1"]
