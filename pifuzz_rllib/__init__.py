"""pifuzz-rllib: action-policy testing (π-fuzz) and testing-guided training for RLlib policies.

The data flow, one module per step: ``domains`` (make an env, snapshot,
restore, relax) -> ``fuzzer`` (the pair pool D) -> ``pool`` (D on disk) ->
``oracle`` / ``oracle_workers`` (bug verdicts, on Ray) -> ``multiset`` (the
bug multiset C) -> ``results`` (the test log).
"""

__version__ = "0.1.0"
