# Nightly portfolio as an Indexed Job: one pod per shard on a shared volume mounted at /data
# (nightly/ with the manifest and routes, shards/ and reports/ written there). Apply the merge
# Job (merge-job.yaml) after this one has finished, whatever its pods' outcome.
apiVersion: batch/v1
kind: Job
metadata: { name: routes2report-nightly }
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 8
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: routes2report:latest
          workingDir: /data
          command: ["sh", "-c"]
          # Exit 1 = some routes failed, the shard folder is complete: the pod succeeds (a
          # failed pod would be retried for nothing). Exit 2 or worse fails the pod.
          args:
            - |
              routes2report portfolio nightly/portfolio.toml --shard ${JOB_COMPLETION_INDEX}/8 --out shards/shard-${JOB_COMPLETION_INDEX} || test $? -eq 1
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes: [{ name: data, persistentVolumeClaim: { claimName: routes2report-data } }]
