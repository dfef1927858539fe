# Merges tonight's shards into reports/<date>, compares with reports/last when it exists, then
# points reports/last at tonight (a new link renamed over the old one). Exit 1 of merge (some
# routes failed; the output is complete) rotates and succeeds; exit 2 (a stale or missing shard)
# fails the Job and leaves reports/last alone.
apiVersion: batch/v1
kind: Job
metadata: { name: routes2report-merge }
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: routes2report:latest
          workingDir: /data
          command: ["bash", "-c"]
          args:
            - |
              night=$(date +%F); mkdir -p reports; b=(); if [ -e reports/last/results.parquet ]; then b=(--baseline reports/last); fi; routes2report merge shards/shard-* --manifest nightly/portfolio.toml --out reports/$night "${b[@]}"; s=$?; if [ $s -le 1 ]; then ln -sfn $night reports/.last.new && mv -T reports/.last.new reports/last && exit 0; fi; exit $s
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes: [{ name: data, persistentVolumeClaim: { claimName: routes2report-data } }]
