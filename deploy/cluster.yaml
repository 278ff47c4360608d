# Ray cluster launcher config: `ray up deploy/cluster.yaml` from the repository root (AWS here; for another
# cloud change `provider` and each `node_config`). Three node types:
#   head     the drivers (`pifuzz sweep` as a Ray job, and Tune), with few CPUs of its own
#   learner  learners and env runners: CPUs only
#   oracle   oracle workers: its cores are offered as the custom resource `oracle`, and no CPU, so nothing
#            but the oracle workers of configs with `oracle.resources: {oracle: 1}` lands there
# The autoscaler grows each worker type on its own, between min_workers and max_workers, from the demand
# of the trials' placement groups: the oracle type scales with the oracle workers the trials ask for.
cluster_name: pifuzz
max_workers: 40
upscaling_speed: 1.0
idle_timeout_minutes: 10
auth_mode: token             # `ray up` ships your token (~/.ray/auth_token) and sets RAY_AUTH_MODE=token on every node

provider:
  type: aws
  region: us-west-2
  cache_stopped_nodes: false

auth:
  ssh_user: ubuntu

available_node_types:
  head:
    resources: {CPU: 2}
    node_config:
      InstanceType: m7i.large
      ImageId: latest_dlami
  learner:
    min_workers: 1
    max_workers: 8
    resources: {CPU: 16}
    node_config:
      InstanceType: m7i.4xlarge
      ImageId: latest_dlami
  oracle:
    min_workers: 0
    max_workers: 32
    resources: {CPU: 0, oracle: 16}   # one oracle worker per core
    node_config:
      InstanceType: c7i.4xlarge
      ImageId: latest_dlami

head_node_type: head

# The checkout is synced to every node and installed there. The trials' run folders and the pool must be on
# storage that every node mounts at the same path (e.g. EFS at /shared: add its mount to setup_commands).
file_mounts:
  ~/pifuzz-rllib: .
rsync_exclude: [.venv, runs, pools, "**/__pycache__"]

setup_commands:
  - python3 -m pip install --upgrade pip
  - python3 -m pip install -e ~/pifuzz-rllib   # the project and its pinned Ray, torch (CPU), envs
