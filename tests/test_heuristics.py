"""The constant bars of the traffic domains play the meta-action their name says, on that domain only."""

from __future__ import annotations

import numpy as np
import pytest

from pifuzz_rllib.core import domains
from pifuzz_rllib.core.errors import PifuzzError
from pifuzz_rllib.core.oracle import probe_policy
from pifuzz_rllib.examples.heuristics import constant, highway_slower, intersection_faster


@pytest.mark.parametrize(
    ("name", "policy", "label"),
    [("highway", highway_slower, "SLOWER"), ("intersection", intersection_faster, "FASTER")],
)
def test_traffic_bar_plays_its_named_meta_action(name, policy, label):
    env = domains.get(name, sim="highway-env").make_env()
    obs, _ = env.reset(seed=0)
    actions = policy(np.stack([obs, obs, obs]))
    assert actions.shape == (3,) and len(set(actions.tolist())) == 1
    assert env.unwrapped.action_type.actions[int(actions[0])] == label


def test_constant_declares_its_domains_and_probe_refuses_others():
    obs = np.zeros((2, 25), dtype=np.float32)
    env = domains.get("highway", sim="highway-env").make_env()
    probe_policy(highway_slower, obs, env.action_space, "highway_slower", "highway")
    with pytest.raises(PifuzzError, match="written for intersection, not for this pool's domain highway"):
        probe_policy(intersection_faster, obs, env.action_space, "intersection_faster", "highway")
    anywhere = constant(1)
    assert not hasattr(anywhere, "domains")
    probe_policy(anywhere, obs, env.action_space, "constant(1)", "highway")
    assert anywhere(obs).tolist() == [1, 1]
