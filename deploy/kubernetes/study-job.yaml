# An untested example (docs/studies.md): nothing in the repository builds this image or runs this Job.
apiVersion: batch/v1
kind: Job
metadata: {name: upsps-study}
spec:
  completions: 100
  parallelism: 20
  completionMode: Indexed
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: study
          image: registry.example/upsps-twin:latest
          command: ["sh", "-c", "upsps-twin study --config /study/study.toml --out /results/shard-$JOB_COMPLETION_INDEX --jobs 4"]
          env: [{name: UPSPS_SHARD_COUNT, value: "100"}]
          resources: {requests: {cpu: "4"}}
          volumeMounts: [{name: results, mountPath: /results}, {name: study, mountPath: /study}]
      volumes:
        - {name: results, persistentVolumeClaim: {claimName: upsps-results}}
        - {name: study, configMap: {name: upsps-study}}
