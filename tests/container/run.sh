#!/usr/bin/env bash
# Builds the real docker/Dockerfile without a Docker engine and checks the image works:
#   1. a Debian 12 base image made by debootstrap from Debian's archive (cached in
#      $ASTROCONV_CONTAINER_CACHE, default /var/tmp/astroconv-container), imported with buildah;
#   2. `buildah bud --isolation chroot` of docker/Dockerfile on that base (the builder stage runs
#      scripts/install-deps.sh and the CMake build, as the README does);
#   3. the server started inside the image with `buildah run` (its default command and
#      environment: the baked-in default bundle), then health, info and a prediction asked from
#      the host with build/bin/astroconv-client; the user, the exposed ports and the HEALTHCHECK
#      read from the image's configuration.
# Needs root, buildah and debootstrap (scripts/install-deps.sh). Usage: run.sh [SOURCE_DIR]
# Cost on the 2-core machine: docs/BENCHMARKS.md ("Container").
set -euo pipefail
SRC="$(cd "${1:-$(dirname "$0")/../..}" && pwd)"
CACHE="${ASTROCONV_CONTAINER_CACHE:-/var/tmp/astroconv-container}"
# The Debian archive this machine's apt uses (CI reaches only that), else deb.debian.org.
apt_mirror() {
  local m=""
  if [ -f /etc/apt/sources.list.d/debian.sources ]; then
    m=$(awk '/^URIs:/ && $2 !~ /security/ {print $2; exit}' /etc/apt/sources.list.d/debian.sources)
  fi
  if [ -z "$m" ] && [ -f /etc/apt/sources.list ]; then
    m=$(awk '$1 == "deb" && $0 !~ /security/ {for (i = 2; i <= NF; i++) if ($i ~ /^https?:/) {print $i; exit}}' /etc/apt/sources.list)
  fi
  echo "${m:-http://deb.debian.org/debian}"
}
MIRROR="${ASTROCONV_DEBIAN_MIRROR:-$(apt_mirror)}"
B=(buildah --storage-driver vfs)
PORT=$((30000 + RANDOM % 20000))
mkdir -p "$CACHE"
say() { echo "container: $*"; }
. "$SRC/tests/lib/checks.sh"

t0=$(date +%s)
if ! "${B[@]}" inspect --type image localhost/astroconv-base:debian12 >/dev/null 2>&1; then
  if [ ! -s "$CACHE/debian12-rootfs.tar" ]; then
    say "debootstrap bookworm from $MIRROR"
    rm -rf "$CACHE/rootfs"
    debootstrap --variant=minbase bookworm "$CACHE/rootfs" "$MIRROR" >"$CACHE/debootstrap.log" 2>&1 \
      || { tail -20 "$CACHE/debootstrap.log"; exit 1; }
    # The image's apt sources: the same mirror.
    echo "deb $MIRROR bookworm main" >"$CACHE/rootfs/etc/apt/sources.list"
    tar -C "$CACHE/rootfs" -cf "$CACHE/debian12-rootfs.tar" .
    rm -rf "$CACHE/rootfs"
  fi
  say "importing the base image"
  ctr=$("${B[@]}" from scratch)
  "${B[@]}" add "$ctr" "$CACHE/debian12-rootfs.tar" / >/dev/null
  "${B[@]}" config --cmd /bin/bash "$ctr"
  "${B[@]}" commit --quiet "$ctr" localhost/astroconv-base:debian12 >/dev/null
  "${B[@]}" rm "$ctr" >/dev/null
fi
t1=$(date +%s)
say "building docker/Dockerfile"
"${B[@]}" bud --isolation chroot --layers=false --format docker --build-arg BASE=localhost/astroconv-base:debian12 \
  -f "$SRC/docker/Dockerfile" -t localhost/astroconv:test "$SRC" >"$CACHE/build.log" 2>&1 \
  || { tail -40 "$CACHE/build.log"; exit 1; }
t2=$(date +%s)

# The image's configuration, as a container runtime reads it.
"${B[@]}" inspect --type image localhost/astroconv:test >"$CACHE/image.json"
field() { /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($1)" "$CACHE/image.json"; }
check "image runs as the non-root user" [ "$(field "d['OCIv1']['config']['User']")" = "10001:10001" ]
check "image exposes the gRPC and metrics ports" [ "$(field "sorted(d['OCIv1']['config']['ExposedPorts'])")" = "['50051/tcp', '9464/tcp']" ]
check "image HEALTHCHECK runs astroconv-client health" [ "$(field "d['Docker']['config']['Healthcheck']['Test']")" = "['CMD', 'astroconv-client', '--target', '127.0.0.1:50051', '--deadline-ms', '2000', 'health']" ]
check "image serves the baked-in bundle by default" [ "$(field "[e for e in d['OCIv1']['config']['Env'] if e.startswith('ASTROCONV_MODELS=')]")" = "['ASTROCONV_MODELS=/opt/astroconv/models/default.bundle']" ]
size=$("${B[@]}" images --format '{{.Size}}' localhost/astroconv:test 2>/dev/null | head -1)

ctr=$("${B[@]}" from localhost/astroconv:test)
cleanup() { [ -n "${SERVER:-}" ] && kill "$SERVER" 2>/dev/null; "${B[@]}" rm "$ctr" >/dev/null 2>&1 || true; }
trap cleanup EXIT
# The image's own command and environment, with only the address changed (chroot isolation
# shares the host's network).
"${B[@]}" run --isolation chroot --env ASTROCONV_LISTEN="127.0.0.1:$PORT" --env ASTROCONV_METRICS_LISTEN="127.0.0.1:$((PORT + 1))" \
  "$ctr" -- astroconv-server >"$CACHE/server.log" 2>&1 &
SERVER=$!
C="$SRC/build/bin/astroconv-client"
for _ in $(seq 100); do "$C" --target "127.0.0.1:$PORT" --deadline-ms 500 health >/dev/null 2>&1 && break; sleep 0.2; done
check "health from the host: SERVING" [ "$("$C" --target "127.0.0.1:$PORT" health)" = "SERVING" ]
check "the image serves its default bundle" [ "$("$C" --target "127.0.0.1:$PORT" info --json | /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); print(d['bundle']['path'], d['robots'])")" = "/opt/astroconv/models/default.bundle 487" ]
check "a prediction from the host" bash -c "'$C' --target 127.0.0.1:$PORT predict --random --seed 1 --json | /usr/bin/python3 -c \"import json,sys; d=json.load(sys.stdin); sys.exit(0 if len(d['robots']) == 487 and 0 < d['predicted_convergence_rate'] < 1 else 1)\""
check "the image's client answers its own HEALTHCHECK" "${B[@]}" run --isolation chroot "$ctr" -- astroconv-client --target "127.0.0.1:$PORT" health
check "the server runs as uid 10001" [ "$(ps -o uid= -p "$(pgrep -f "astroconv-server" -n)" | tr -d ' ')" = "10001" ]
kill -TERM "$(pgrep -f "astroconv-server" -n)"
wait "$SERVER" || true
SERVER=""
check "graceful stop logged" grep -q '"msg":"stopped"' "$CACHE/server.log"
# ASTROCONV_MODELS selects a bundle mounted at /models instead of the baked-in one.
"$SRC/build/bin/astroconv" simulate --runs 12 --seed 3 --out "$CACHE/mounted.h5" --overwrite --quiet >/dev/null
"$SRC/build/bin/astroconv" train --data "$CACHE/mounted.h5" --out "$CACHE/mounted.bundle" --quiet >/dev/null
chmod 644 "$CACHE/mounted.bundle"
MOUNTED_ID=$("$SRC/build/bin/astroconv" bundle inspect "$CACHE/mounted.bundle" --json | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['checksum'])")
"${B[@]}" run --isolation chroot -v "$CACHE/mounted.bundle:/models/current.bundle:ro" --env ASTROCONV_MODELS=/models/current.bundle \
  --env ASTROCONV_LISTEN="127.0.0.1:$PORT" --env ASTROCONV_METRICS_LISTEN="127.0.0.1:$((PORT + 1))" \
  "$ctr" -- astroconv-server >"$CACHE/server2.log" 2>&1 &
SERVER=$!
for _ in $(seq 100); do "$C" --target "127.0.0.1:$PORT" --deadline-ms 500 health >/dev/null 2>&1 && break; sleep 0.2; done
check "ASTROCONV_MODELS serves a bundle mounted at /models" [ "$("$C" --target "127.0.0.1:$PORT" info --json | /usr/bin/python3 -c "import json,sys; d=json.load(sys.stdin); print(d['bundle']['bundle_id'], d['bundle']['path'])")" = "$MOUNTED_ID /models/current.bundle" ]
kill -TERM "$(pgrep -f "astroconv-server" -n)"
wait "$SERVER" || true
SERVER=""
t3=$(date +%s)
say "base image $((t1 - t0)) s, image build $((t2 - t1)) s, run checks $((t3 - t2)) s; image size ${size}"
summary
