"""The method without Ray or RLlib: domains, the fuzzer (D), the oracle (verdicts), the multiset C and p*."""
