# The paper's experiment as a Kubernetes Indexed Job: pod k runs shard k+1 of N of `asv eval`
# into a shared volume; k8s_eval_merge.yaml merges the shards once this Job completes:
#
#   kubectl apply -f deploy/k8s_eval.yaml
#   kubectl wait --for=condition=complete job/asv-eval --timeout=24h
#   kubectl apply -f deploy/k8s_eval_merge.yaml
#
# The image holds the released binary at /opt/asv/target/release/asv and the repository's
# params/ and models/ beside it (/opt/asv); the PersistentVolumeClaim `asv-results` is shared
# (ReadWriteMany). Set N in both `completions` and ASV_SHARDS; extra eval options go in `args`.
apiVersion: batch/v1
kind: Job
metadata:
  name: asv-eval
  labels: {part: shards}
spec:
  completionMode: Indexed
  completions: 20
  parallelism: 20
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.org/asv:latest   # your build of this repository
          workingDir: /opt/asv
          env:
            - {name: ASV_SHARDS, value: "20"}
            - {name: RAYON_NUM_THREADS, value: "2"}
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec /opt/asv/target/release/asv eval
              --shard $((JOB_COMPLETION_INDEX + 1))/$ASV_SHARDS
              --out /results/shard_$((JOB_COMPLETION_INDEX + 1))
          resources:
            requests: {cpu: "2", memory: 2Gi}
            limits: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: asv-results}
