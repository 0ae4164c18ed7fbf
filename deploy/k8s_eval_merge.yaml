# Merges the shards that deploy/k8s_eval.yaml wrote to the volume `asv-results` into
# /results/merged (the tables, files and figures of one `asv eval` run). Apply it once that Job
# has completed.
apiVersion: batch/v1
kind: Job
metadata:
  name: asv-eval-merge
  labels: {part: merge}
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.org/asv:latest
          workingDir: /opt/asv
          command: ["/bin/sh", "-c"]
          args: ["exec /opt/asv/target/release/asv eval merge /results/shard_* --out /results/merged"]
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: asv-results}
