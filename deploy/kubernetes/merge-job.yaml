# Merges the shards of sweep-job.yaml into /data/result (records, summary.md, summary.csv,
# plots). Fails (exit 2) listing the missing shards when some are missing.
apiVersion: batch/v1
kind: Job
metadata:
  name: rescue-sim-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: rescue-sim:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              rescue-sim merge --out /data/result /data/shards/records-*-of-*.*;
              c=$?; [ $c -eq 1 ] && exit 0; exit $c
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: rescue-sim-data
