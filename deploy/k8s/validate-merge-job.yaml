# Merges the shards of validate-indexed-job.yaml into /shared/report/merged
# (report.json and report.html of one unsharded run) and applies the gate:
# the Job succeeds when the gate passes (exit 1: gate failed; 2: a shard
# missing or not of this run).
#   kubectl apply -f deploy/k8s/validate-merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: calica-validate-merge
spec:
  completions: 1
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: calica
          image: registry.example.com/calica:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec "$CALICA" validate --merge "$OUT"/shard-* --out "$OUT/merged"
          env:
            - {name: CALICA, value: calica}
            - {name: OUT, value: /shared/report}
          resources:
            requests: {cpu: "1", memory: 2Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: calica-shared}
