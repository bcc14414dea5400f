#!/usr/bin/env bash
# The README's first command: installs the dependencies, builds, makes the embedded default
# (3,500 constrained runs on the 487-robot layout, data/default-stack.h5 and data/default.h5, the
# pooled MLP and the stacked model bundle trained from them, models/default.pool and
# models/default.bundle, scored on 320 held-out runs: about 5 minutes on 2 cores, reused when
# rerun; models/default.recipe), then starts
# astroconv-server on that bundle IN THE BACKGROUND and answers a sample query with
# astroconv-client. The server keeps running; stop it with
#     kill "$(cat build/astroconv-server.pid)"
# (its log is build/astroconv-server.log). ASTROCONV_LISTEN changes the address (default
# 127.0.0.1:50051).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
bash scripts/make-default-bundle.sh
build/bin/astroconv dataset summary data/default.h5

LISTEN="${ASTROCONV_LISTEN:-127.0.0.1:50051}"
PIDFILE=build/astroconv-server.pid
if [ -f "$PIDFILE" ] && kill -0 "$(cat "$PIDFILE")" 2>/dev/null; then
  echo "quickstart: stopping the server started before (pid $(cat "$PIDFILE"))"
  kill "$(cat "$PIDFILE")"
  while kill -0 "$(cat "$PIDFILE")" 2>/dev/null; do sleep 0.2; done
fi
nohup build/bin/astroconv-server --models models/default.bundle --listen "$LISTEN" \
  >build/astroconv-server.log 2>&1 &
echo $! >"$PIDFILE"
for _ in $(seq 300); do
  if build/bin/astroconv-client --target "$LISTEN" --deadline-ms 500 health >/dev/null 2>&1; then break; fi
  if ! kill -0 "$(cat "$PIDFILE")" 2>/dev/null; then
    echo "quickstart: the server did not start:"; cat build/astroconv-server.log; exit 1
  fi
  sleep 0.1
done
echo
echo "astroconv-server is running in the background on $LISTEN (pid $(cat "$PIDFILE"), log build/astroconv-server.log)."
echo "A sample query, a random assignment of the 487 robots (first 10 robots shown):"
# sed reads the whole table (head would close the pipe early, and under pipefail the client's
# SIGPIPE would end this script with status 141 before it says how to stop the server).
build/bin/astroconv-client --target "$LISTEN" predict --random --seed 1 | sed -n '1,13p'
echo "..."
echo
echo "More: build/bin/astroconv-client --target $LISTEN info | rank --random 16 --seed 1 | bench --requests 200 --concurrency 4"
echo "Stop the server: kill \"\$(cat $PIDFILE)\""
