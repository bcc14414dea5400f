# The predictor beside the observatory scheduler. `scheduler` stands in for the real one: it
# proposes assignments and asks the predictor (through astroconv-client) which robots converge,
# every 30 s. The bundle comes from a volume (seeded from the image's default bundle); the root
# file systems are read-only.
#
#   docker build -f docker/Dockerfile -t astroconv . && docker compose -f docker/compose.yaml up
name: astroconv
services:
  predictor:
    image: astroconv:latest
    restart: unless-stopped
    read_only: true
    environment:
      ASTROCONV_MODELS: /models/current.bundle
      ASTROCONV_LISTEN: 0.0.0.0:50051
      ASTROCONV_METRICS_LISTEN: 0.0.0.0:9464
    ports:
      - "50051:50051"
      - "9464:9464"
    volumes:
      - models:/models:ro
    depends_on:
      seed-models:
        condition: service_completed_successfully
    healthcheck:
      test: ["CMD", "astroconv-client", "--target", "127.0.0.1:50051", "--deadline-ms", "2000", "health"]
      interval: 10s
      timeout: 3s
      retries: 3
      start_period: 10s
    stop_grace_period: 20s
  # Copies the image's default bundle to the volume once (a training job replaces it later:
  # write under another name, then rename to current.bundle; the predictor reloads by itself).
  seed-models:
    image: astroconv:latest
    read_only: true
    user: "10001:10001"
    command: ["/bin/sh", "-c", "[ -f /models/current.bundle ] || (cp /opt/astroconv/models/default.bundle /models/.seed.tmp && mv /models/.seed.tmp /models/current.bundle)"]
    volumes:
      - models:/models
  scheduler:
    image: astroconv:latest
    restart: unless-stopped
    read_only: true
    environment:
      ASTROCONV_TARGET: predictor:50051
    command: ["/bin/sh", "-c", "i=0; while true; do i=$$((i + 1)); astroconv-client predict --random --seed $$i --threshold 0.75 | head -2; sleep 30; done"]
    depends_on:
      predictor:
        condition: service_healthy
volumes:
  models: {}
