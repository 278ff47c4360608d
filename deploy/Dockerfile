# The image of deploy/kuberay/rayjob.yaml: Ray's own image of the Ray version the project pins, with the
# project installed. Build it from the repository root:
#   docker build -f deploy/Dockerfile -t REGISTRY/pifuzz-rllib:TAG .
FROM rayproject/ray:2.61.0-py311-cpu
WORKDIR /home/ray/pifuzz-rllib
COPY --chown=ray:users . .
RUN pip install --no-cache-dir -e .
