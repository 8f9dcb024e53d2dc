# The volume every shard writes its records to (ReadWriteMany: pods on several nodes).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rescue-sim-data
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 1Gi
