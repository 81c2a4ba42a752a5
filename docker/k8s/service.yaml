# One port for REST and gRPC. Replicas are stateless (each has its own warm-start cache); for
# better cache hits a gateway may route by a hash of the request's model (optional).
apiVersion: v1
kind: Service
metadata:
  name: bearing-server
spec:
  selector: {app: bearing-server}
  ports:
    - {name: http, port: 8080, targetPort: http, appProtocol: kubernetes.io/h2c}
