# lunar-lander on a cluster (deploy/cluster.yaml, deploy/kuberay/rayjob.yaml): the shipped config, with the
# oracle workers on the oracle nodes, which offer their cores as the `oracle` resource and no CPU.
base: lunar-lander
oracle:
  num_cpus: 0              # the learner nodes' CPUs stay for learners and env runners
  resources: {oracle: 1}   # one core of an oracle node per worker
  start_timeout: 900       # the autoscaler may first have to boot an oracle node
