"""The RLlib glue: policies from weights and checkpoints, the run's AlgorithmConfig, and the callbacks and
env wrapper that start episodes from C."""

import logging

# RLlib's RLModule.__init__ builds an RLModuleConfig itself, so every module built the current way logs
# "`RLModule(config=[RLModuleConfig object])` has been deprecated" (ray-project/ray#51630): a notice about
# RLlib's own code that a user can do nothing about. Only that notice is dropped.
RLMODULE_CONFIG_NOTICE = "RLModule(config=[RLModuleConfig object])"


def _not_the_rlmodule_config_notice(record: logging.LogRecord) -> bool:
    return RLMODULE_CONFIG_NOTICE not in record.getMessage()


logging.getLogger("ray._common.deprecation").addFilter(_not_the_rlmodule_config_notice)
