# A radray walk-through on Kubernetes: the solve as a Job, the frames as an Indexed Job (each
# pod renders the frame JOB_COMPLETION_INDEX of --frames, as `--frame auto` reads it), and a
# last Job that checks every frame and encodes the MP4. Kubernetes has no job dependencies:
# apply them in order, waiting for each (see farm/README.md):
#
#   kubectl apply -f radray-walkthrough.yaml -l step=solve
#   kubectl wait --for=condition=complete --timeout=24h job/radray-solve
#   kubectl apply -f radray-walkthrough.yaml -l step=frames
#   kubectl wait --for=condition=complete --timeout=24h job/radray-frames
#   kubectl apply -f radray-walkthrough.yaml -l step=video
#
# Every pod mounts the same ReadWriteMany volume at /work (the scene in /work/scene.glb, the
# solution, the frames): storage all nodes see, such as NFS or CephFS. The image is any with the
# radray binary on its PATH (and ffmpeg for the video step). A pod that is evicted or fails is
# retried (backoffLimitPerIndex); radray writes only whole files under their final names, so a
# retry renders its frame again from the start, and --skip-existing makes a rerun of the whole
# Job render only frames that are missing or stale. The solve resumes from its --checkpoint
# after an eviction: Kubernetes sends SIGTERM and waits terminationGracePeriodSeconds, in which
# radray saves its state.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: radray-work
  labels: { step: solve }
spec:
  accessModes: [ReadWriteMany]
  resources: { requests: { storage: 20Gi } }
---
apiVersion: batch/v1
kind: Job
metadata:
  name: radray-solve
  labels: { step: solve }
spec:
  backoffLimit: 6
  template:
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 180
      containers:
        - name: solve
          image: radray:latest
          args: ["solve", "/work/scene.glb", "-o", "/work/solution.radray", "--checkpoint", "/work/solve.checkpoint"]
          resources: { requests: { cpu: "8", memory: 16Gi } }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes: [{ name: work, persistentVolumeClaim: { claimName: radray-work } }]
---
apiVersion: batch/v1
kind: Job
metadata:
  name: radray-frames
  labels: { step: frames }
spec:
  completionMode: Indexed
  completions: 120          # frames 0..119: one pod a frame
  parallelism: 16
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: frame
          image: radray:latest
          args: ["render", "/work/scene.glb", "--camera", "walk", "--solution", "/work/solution.radray",
                 "--fps", "24", "--frames", "0..119", "--frame", "auto", "--skip-existing",
                 "--width", "1280", "--height", "720", "-o", "/work/frames/walk.####.exr"]
          resources: { requests: { cpu: "4", memory: 8Gi } }
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes: [{ name: work, persistentVolumeClaim: { claimName: radray-work } }]
---
apiVersion: batch/v1
kind: Job
metadata:
  name: radray-video
  labels: { step: video }
spec:
  backoffLimit: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: video
          image: radray:latest
          # Every frame checked against the render's fingerprint (any missing one rendered
          # here), then /work/frames/walk.mp4 through ffmpeg.
          args: ["render", "/work/scene.glb", "--camera", "walk", "--solution", "/work/solution.radray",
                 "--fps", "24", "--frames", "0..119", "--skip-existing",
                 "--width", "1280", "--height", "720", "-o", "/work/frames/walk.####.exr"]
          volumeMounts: [{ name: work, mountPath: /work }]
      volumes: [{ name: work, persistentVolumeClaim: { claimName: radray-work } }]
