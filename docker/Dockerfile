# astroconv's container image: the server (and the offline program and client) beside the
# observatory scheduler. Multi-stage: the builder uses the project's own install and build
# scripts, as the README and CI do; the runtime stage holds only the programs, their runtime
# libraries, the default bundle and the tuned hyperparameters.
#
#   docker build -f docker/Dockerfile -t astroconv .            (or: buildah bud, tests/container/)
#   docker run -p 50051:50051 -p 9464:9464 astroconv
#   docker run -v /srv/bundles:/models:ro -e ASTROCONV_MODELS=/models/current.bundle astroconv
#
# BASE: a Debian 12 image (tests/container/ makes one with debootstrap; no registry needed).
ARG BASE=debian:12

FROM ${BASE} AS builder
WORKDIR /src
COPY . /src
# The README's install and build commands; the tests run in CI (scripts/test.sh), not here.
RUN bash scripts/install-deps.sh \
 && bash scripts/build.sh \
 && bash scripts/make-default-bundle.sh \
 && strip build/bin/astroconv build/bin/astroconv-server build/bin/astroconv-client

FROM ${BASE}
# The runtime libraries of the three programs (ldd, mapped to Debian 12 packages).
RUN apt-get update -q \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
      libabsl20220623 libgrpc++1.51 libgrpc29 libprotobuf32 libhdf5-103-1 libsvm3 libspdlog1.10 libfmt9 \
      libprometheus-cpp-core1.0 libprometheus-cpp-pull1.0 libcivetweb1 zlib1g ca-certificates \
      coinor-libcbc3 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 astroconv \
 && useradd --system --uid 10001 --gid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin astroconv \
 && mkdir -p /models && chown 10001:10001 /models
COPY --from=builder /src/build/bin/astroconv /src/build/bin/astroconv-server /src/build/bin/astroconv-client /usr/local/bin/
COPY --from=builder /src/models/default.bundle /opt/astroconv/models/default.bundle
COPY --from=builder /src/models/*.csv /src/models/default.recipe /opt/astroconv/models/
USER 10001:10001
# The default bundle baked in; ASTROCONV_MODELS (e.g. a bundle mounted at /models) and
# ASTROCONV_LISTEN override it (docs/SERVING.md: every flag has its variable).
ENV ASTROCONV_MODELS=/opt/astroconv/models/default.bundle \
    ASTROCONV_LISTEN=0.0.0.0:50051 \
    ASTROCONV_METRICS_LISTEN=0.0.0.0:9464 \
    ASTROCONV_LOG_FORMAT=json
EXPOSE 50051 9464
HEALTHCHECK --interval=10s --timeout=3s --start-period=10s --retries=3 \
  CMD ["astroconv-client", "--target", "127.0.0.1:50051", "--deadline-ms", "2000", "health"]
STOPSIGNAL SIGTERM
CMD ["astroconv-server"]
