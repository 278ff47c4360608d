"""The one Ray session of the test run: 2 local CPUs, a small object store, 2 units of a custom resource."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def ray_session():
    import ray
    import toy

    ray.cloudpickle.register_pickle_by_value(toy)  # the test domain travels to workers by value
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    # "oracle": a custom resource, as a cluster's oracle nodes would offer it.
    ray.init(
        address="local",
        num_cpus=2,
        resources={"oracle": 2},
        include_dashboard=False,
        object_store_memory=200 * 1024**2,
        log_to_driver=False,
    )
    assert ray.cluster_resources()["CPU"] == 2
    yield ray
    ray.shutdown()
