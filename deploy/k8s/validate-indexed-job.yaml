# Sharded `calica validate` as a Kubernetes Indexed Job: pod K of N runs the
# suite's scenarios i with i mod N = K into /shared/report/shard-K. A shard
# whose gate failed (exit 1) still completes: the merge judges.
#   kubectl apply -f deploy/k8s/validate-indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=2h job/calica-validate
#   kubectl apply -f deploy/k8s/validate-merge-job.yaml
# SHARDS must equal spec.completions.
apiVersion: batch/v1
kind: Job
metadata:
  name: calica-validate
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 4
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: calica
          image: registry.example.com/calica:latest
          command: ["/bin/sh", "-c"]
          args:
            - '"$CALICA" validate --suite "$SUITE" --model "$MODEL" --threads 2 --shard "$JOB_COMPLETION_INDEX/$SHARDS" --out "$OUT/shard-$JOB_COMPLETION_INDEX" || [ $? -eq 1 ]'
          env:
            - {name: SHARDS, value: "4"}
            - {name: CALICA, value: calica}
            - {name: SUITE, value: /opt/calica/assets/suites/default.yaml}
            - {name: MODEL, value: /opt/calica/assets/models/calica-s.safetensors}
            - {name: OUT, value: /shared/report}
          resources:
            requests: {cpu: "2", memory: 8Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: calica-shared}
