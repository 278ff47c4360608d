"""pifuzz-rllib: action-policy testing (π-fuzz) and testing-guided training for RLlib policies.

The data flow, one subpackage per layer (imports point down only):

- ``core``: ``domains`` (make an env, snapshot, restore, relax, outcome) -> ``fuzzer`` (the pair pool D)
  -> ``oracle`` (bug verdicts) -> ``multiset`` (the bug multiset C); ``pstar`` (p*);
- ``io``: D, test results, C and the run's logs and checkpoints on disk;
- ``rllib`` and ``distributed``: RLlib policies, callbacks and config; Ray workers, the C actor, sweeps;
- ``training`` (Algorithm 1), ``report`` (Fig. 1 and Fig. 2) and ``cli``.
"""

__version__ = "0.1.0"
