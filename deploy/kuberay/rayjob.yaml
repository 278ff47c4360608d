# A KubeRay RayJob (KubeRay >= 1.5.1, for authOptions): a RayCluster with a learner group and an oracle group
# that autoscale apart, running one `pifuzz sweep`. The image is deploy/Dockerfile's; /shared is storage every
# pod mounts (a ReadWriteMany volume), holding the pool and the sweep's storage folder.
#   kubectl apply -f deploy/kuberay/rayjob.yaml
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: pifuzz-lunar-sweep
spec:
  entrypoint: >-
    pifuzz sweep --config deploy/configs/lunar-lander-cluster.yaml --pool /shared/pools/lunar-200.parquet
    --seeds 0 1 2 3 4 --workers 8 --storage /shared/sweeps/lunar
  submissionMode: K8sJobMode
  shutdownAfterJobFinishes: true
  ttlSecondsAfterFinished: 3600
  rayClusterSpec:
    rayVersion: "2.61.0"
    enableInTreeAutoscaling: true
    authOptions:
      mode: token            # the operator creates the token's Secret and sets RAY_AUTH_MODE / RAY_AUTH_TOKEN
    headGroupSpec:
      rayStartParams:
        num-cpus: "2"        # the drivers: the sweep and Tune
        dashboard-host: "0.0.0.0"
      template:
        spec:
          containers:
            - name: ray-head
              image: REGISTRY/pifuzz-rllib:latest
              resources:
                requests: {cpu: "2", memory: 8Gi}
                limits: {cpu: "2", memory: 8Gi}
              ports:
                - {containerPort: 6379, name: gcs-server}
                - {containerPort: 8265, name: dashboard}
              volumeMounts:
                - {name: shared, mountPath: /shared}
          volumes:
            - name: shared
              persistentVolumeClaim: {claimName: pifuzz-shared}
    workerGroupSpecs:
      - groupName: learner   # learners and env runners
        replicas: 1
        minReplicas: 1
        maxReplicas: 8
        rayStartParams:
          num-cpus: "16"
        template:
          spec:
            containers:
              - name: ray-worker
                image: REGISTRY/pifuzz-rllib:latest
                resources:
                  requests: {cpu: "16", memory: 32Gi}
                  limits: {cpu: "16", memory: 32Gi}
                volumeMounts:
                  - {name: shared, mountPath: /shared}
            volumes:
              - name: shared
                persistentVolumeClaim: {claimName: pifuzz-shared}
      - groupName: oracle    # oracle workers only: the cores are offered as `oracle`, and no CPU
        replicas: 0
        minReplicas: 0
        maxReplicas: 32
        rayStartParams:
          num-cpus: "0"
          resources: '"{\"oracle\": 16}"'
        template:
          spec:
            containers:
              - name: ray-worker
                image: REGISTRY/pifuzz-rllib:latest
                resources:
                  requests: {cpu: "16", memory: 16Gi}
                  limits: {cpu: "16", memory: 16Gi}
                volumeMounts:
                  - {name: shared, mountPath: /shared}
            volumes:
              - name: shared
                persistentVolumeClaim: {claimName: pifuzz-shared}
