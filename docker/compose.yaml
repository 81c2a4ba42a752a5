# Two bearing-server replicas behind an nginx gateway.
#   docker compose -f docker/compose.yaml up --build
# REST (HTTP/1.1):  http://localhost:8080/v1/solve     gRPC (h2c):  localhost:8081
services:
  bearing:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: bearing-server:latest
    deploy:
      replicas: 2
      resources:
        limits:
          cpus: "2"
    environment:
      BEARING_LISTEN: 0.0.0.0:8080
      BEARING_LOG_FORMAT: json
      BEARING_WORKERS: "2"
      BEARING_QUEUE_DEPTH: "64"
      BEARING_DEFAULT_TIMEOUT_MS: "60000"
      BEARING_CACHE_MAX_BYTES: "268435456"
      BEARING_CACHE_IDLE_SECS: "600"
      BEARING_BODY_LIMIT_BYTES: "4194304"
    expose:
      - "8080"
  gateway:
    image: nginx:1.27-alpine
    depends_on:
      - bearing
    volumes:
      - ./nginx.conf:/etc/nginx/nginx.conf:ro
    ports:
      - "8080:8080"
      - "8081:8081"
