"""The Ray side: oracle and fuzzer workers sharing D through the object store, the actor holding C, the
session, and Tune sweeps."""
