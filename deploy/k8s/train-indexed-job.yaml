# Data-parallel `calica train` as a Kubernetes Indexed Job: pod K is rank K
# (JOB_COMPLETION_INDEX) of WORLD_SIZE; the headless Service gives pod 0 the
# name calica-train-0.calica-train, where rank 0 hosts the rendezvous store
# (MASTER_ADDR:MASTER_PORT). --resume: a re-created Job continues from the
# checkpoint in the shared volume.
#   kubectl apply -f deploy/k8s/train-indexed-job.yaml
# WORLD_SIZE must equal spec.completions and spec.parallelism (all ranks run at once).
apiVersion: v1
kind: Service
metadata:
  name: calica-train
spec:
  clusterIP: None
  selector:
    job-name: calica-train
  ports:
    - {name: rendezvous, port: 29500}
---
apiVersion: batch/v1
kind: Job
metadata:
  name: calica-train
spec:
  completionMode: Indexed
  completions: 2
  parallelism: 2
  backoffLimit: 0
  template:
    spec:
      subdomain: calica-train
      restartPolicy: Never
      containers:
        - name: calica
          image: registry.example.com/calica:latest
          command: ["/bin/sh", "-c"]
          args:
            - exec "$CALICA" train --config "$CONFIG" --out "$OUT" --resume --rank "$JOB_COMPLETION_INDEX" $TRAIN_ARGS
          env:
            - {name: WORLD_SIZE, value: "2"}
            - {name: MASTER_ADDR, value: calica-train-0.calica-train}
            - {name: MASTER_PORT, value: "29500"}
            - {name: CALICA, value: calica}
            - {name: CONFIG, value: /shared/calica-s-train.yaml}
            - {name: OUT, value: /shared/models/calica-s.safetensors}
            - {name: TRAIN_ARGS, value: ""}
          ports:
            - {containerPort: 29500}
          resources:
            requests: {cpu: "16", memory: 32Gi}
          volumeMounts:
            - {name: shared, mountPath: /shared}
      volumes:
        - name: shared
          persistentVolumeClaim: {claimName: calica-shared}
