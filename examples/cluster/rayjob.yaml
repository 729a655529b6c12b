# An example KubeRay RayJob (`kubectl apply -f rayjob.yaml`): a cluster of pods that runs one
# manifest and goes away. NOT tested here (no Kubernetes on this project's machines); adapt the
# image, resources and where the run directory goes.
# The entrypoint runs on the head pod with RAY_ADDRESS set, so `run` joins this cluster without
# --address. The packaged example manifests are copied out with `python -m pipeline examples`;
# for your own manifest and clips, mount them (a ConfigMap or volume) or use
# runtimeEnvYAML's working_dir. The run directory must outlive the pods: write it to a volume.
apiVersion: ray.io/v1
kind: RayJob
metadata:
  name: studio-graph
spec:
  entrypoint: >-
    python -m pipeline examples /tmp/tp &&
    python -m pipeline run /tmp/tp/manifests/studio-graph.toml --out /runs/studio-graph
  shutdownAfterJobFinishes: true
  rayClusterSpec:
    rayVersion: "2.61.0"
    headGroupSpec:
      rayStartParams: {}
      template:
        spec:
          containers:
            - name: ray-head
              # one image for every pod: FROM rayproject/ray:2.61.0-py311, then
              # RUN pip install transition_pipeline-0.1.0-py3-none-any.whl (same versions)
              image: registry.example.org/transition-pipeline:0.1.0
              resources: {limits: {cpu: "2", memory: 8Gi}}
              volumeMounts: [{name: runs, mountPath: /runs}]
          volumes:
            - name: runs
              persistentVolumeClaim: {claimName: transition-runs}
    workerGroupSpecs:
      - groupName: workers
        replicas: 4
        rayStartParams: {}
        template:
          spec:
            containers:
              - name: ray-worker
                image: registry.example.org/transition-pipeline:0.1.0
                resources: {limits: {cpu: "8", memory: 16Gi}}
