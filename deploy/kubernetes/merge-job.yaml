# Merges tonight's shards into reports/<date>, compares with reports/last when it exists, then
# points reports/last at tonight (a new link renamed over the old one). Exit 1 of merge (some
# routes failed; the output is complete) rotates and succeeds; exit 2 (a stale or missing shard)
# or 3 (the output could not be written) fails the Job and leaves reports/last alone. Only the
# 8 shards of the Indexed Job (shard-0 .. shard-7) are merged: other folders in shards/ are ignored.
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
              night=$(date +%F); mkdir -p reports; s=(); for i in $(seq 0 7); do s+=(shards/shard-$i); done; b=(); if [ -e reports/last/results.parquet ]; then b=(--baseline reports/last); fi; routes2report merge "${s[@]}" --manifest nightly/portfolio.toml --out reports/$night "${b[@]}"; r=$?; if [ $r -le 1 ]; then ln -sfn $night reports/.last.new && mv -T reports/.last.new reports/last && exit 0; fi; exit $r
          volumeMounts: [{ name: data, mountPath: /data }]
      volumes: [{ name: data, persistentVolumeClaim: { claimName: routes2report-data } }]
