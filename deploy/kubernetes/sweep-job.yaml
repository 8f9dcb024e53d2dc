# A study as an Indexed Job: each pod runs shard $JOB_COMPLETION_INDEX of SHARDS (= completions)
# and writes its records to the shared volume; then merge-job.yaml puts them together.
#   kubectl apply -f deploy/kubernetes/pvc.yaml
#   kubectl apply -f deploy/kubernetes/sweep-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/rescue-sim-sweep
#   kubectl apply -f deploy/kubernetes/merge-job.yaml
# Change completions and SHARDS together.
apiVersion: batch/v1
kind: Job
metadata:
  name: rescue-sim-sweep
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 8
  backoffLimitPerIndex: 2
  podFailurePolicy:
    rules:
      # Exit 2 is bad input (an unknown key, an unreadable file): retrying will not help.
      - action: FailJob
        onExitCodes:
          containerName: shard
          operator: In
          values: [2]
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: rescue-sim:latest
          command: ["/bin/sh", "-c"]
          # Exit 1 = the shard ran and some missions failed or touched: a result, not a crash.
          args:
            - >-
              rescue-sim sweep "$STUDY" --out /data/shards --jobs 2
              --shard "$JOB_COMPLETION_INDEX/$SHARDS"; c=$?; [ $c -eq 1 ] && exit 0; exit $c
          env:
            - name: SHARDS
              value: "16"
            - name: STUDY
              value: studies/noise.toml
          resources:
            requests: { cpu: "2", memory: 1Gi }
            limits: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - { name: data, mountPath: /data }
      volumes:
        - name: data
          persistentVolumeClaim:
            claimName: rescue-sim-data
