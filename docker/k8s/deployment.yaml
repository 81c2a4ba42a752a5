apiVersion: apps/v1
kind: Deployment
metadata:
  name: bearing-server
  labels: {app: bearing-server}
spec:
  replicas: 2
  selector:
    matchLabels: {app: bearing-server}
  template:
    metadata:
      labels: {app: bearing-server}
    spec:
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
      terminationGracePeriodSeconds: 90   # in-flight requests finish on SIGTERM
      containers:
        - name: bearing-server
          image: bearing-server:latest
          ports:
            - {name: http, containerPort: 8080}
          env:
            - {name: BEARING_LISTEN, value: "0.0.0.0:8080"}
            - {name: BEARING_LOG_FORMAT, value: json}
            - {name: BEARING_WORKERS, value: "2"}      # the solve pool matches the CPU request
            - {name: BEARING_QUEUE_DEPTH, value: "64"}
          resources:
            requests: {cpu: "2", memory: 512Mi}
            limits: {cpu: "2", memory: 1Gi}
          readinessProbe:
            grpc: {port: 8080, service: bearing.v1.BearingDynamics}
            periodSeconds: 5
          livenessProbe:
            grpc: {port: 8080}
            periodSeconds: 10
            failureThreshold: 3
