# Sharded `calica sim` as a Kubernetes Indexed Job: pod K of N (K =
# JOB_COMPLETION_INDEX, set by Kubernetes) renders its slice of the sequence
# into the shared volume; the union of the N is the unsharded sequence.
#   kubectl apply -f deploy/k8s/sim-indexed-job.yaml
# Edit: image, the claim of the shared volume, the env values. SHARDS must
# equal spec.completions.
apiVersion: batch/v1
kind: Job
metadata:
  name: calica-sim
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: calica
          image: registry.example.com/calica:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec "$CALICA" sim --scene "$SCENE" --frames "$FRAMES" --seed "$SEED" --drift "$DRIFT" --shard "$JOB_COMPLETION_INDEX/$SHARDS" --out "$OUT" --quiet
          env:
            - {name: SHARDS, value: "4"}
            - {name: CALICA, value: calica}
            - {name: SCENE, value: city}
            - {name: FRAMES, value: "400"}
            - {name: SEED, value: "7"}
            - {name: DRIFT, value: thermal+shock}
            - {name: OUT, value: /shared/seq/city7}
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: calica-shared}
