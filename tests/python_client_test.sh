#!/usr/bin/env bash
# The Python client package as a user installs and uses it (issue 16 §3): a fresh virtual
# environment over Debian's python3 packages, `pip install --no-build-isolation ./client/python`,
# a wheel, the package's pytest suite against three live servers (a constrained and a generalized
# bundle, and one that names its robots), the README's Python example and the planner-loop
# example.
# Usage: python_client_test.sh BIN_DIR SOURCE_DIR
set -u
BIN=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
WORK=$(mktemp -d /tmp/astroconv-python-XXXXXX)
PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; [ -n "${KEEP:-}" ] || rm -rf "$WORK"; }
trap cleanup EXIT
PY=/usr/bin/python3
. "$SRC/tests/lib/checks.sh"

# Two small bundles: constrained and generalized.
"$BIN/astroconv" simulate --runs 40 --seed 41 --out "$WORK/c.h5" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/c.h5" --out "$WORK/c.bundle" --quiet >/dev/null
"$BIN/astroconv" simulate --scenario generalized --runs 40 --seed 42 --out "$WORK/g.h5" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/g.h5" --out "$WORK/g.bundle" --quiet >/dev/null
# A bundle that names its robots as an sdss-v-apo bundle does, on a constructed 19-hole wok (made
# here in SDSS-V's table format, not SDSS's tables): positioner ids 3000 + 10 k, six fiducials.
"$BIN/astroconv" layout --robots 19 --csv "$WORK/hex19.csv" >/dev/null
mkdir -p "$WORK/wok"
"$PY" - "$WORK/hex19.csv" "$WORK/wok" <<'PYEOF'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
d = sys.argv[2]
with open(d + "/wokCoords.csv", "w") as f:
    f.write(",wokID,holeID,holeType,xWok,yWok\n")
    for k, r in enumerate(rows):
        f.write("%d,test,H%02d,ApogeeBoss,%s,%s\n" % (k, k, r["x_mm"], r["y_mm"]))
with open(d + "/positionerTable.csv", "w") as f:
    f.write(",positionerID,holeID\n")
    for k in range(len(rows)):
        f.write("%d,%d,H%02d\n" % (k, 3000 + 10 * k, k))
with open(d + "/fiducialCoords.csv", "w") as f:
    f.write(",id,xWok,yWok\n")
    for k in range(6):
        a = math.radians(60 * k)
        f.write("%d,F%d,%.6f,%.6f\n" % (k, k, 67.2 * math.cos(a), 67.2 * math.sin(a)))
PYEOF
"$BIN/astroconv" simulate --layout sdss-v-apo --wok-dir "$WORK/wok" --runs 40 --seed 43 --out "$WORK/w.h5" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/w.h5" --wok-dir "$WORK/wok" --out "$WORK/w.bundle" --quiet >/dev/null
start_server() {  # start_server NAME BUNDLE: sets PORT
  "$BIN/astroconv-server" --models "$2" --listen 127.0.0.1:0 --port-file "$WORK/$1.port" >"$WORK/$1.log" 2>&1 &
  PIDS+=($!)
  for _ in $(seq 100); do [ -s "$WORK/$1.port" ] && break; sleep 0.1; done
  PORT=$(cat "$WORK/$1.port")
}
start_server c "$WORK/c.bundle"
export ASTROCONV_TARGET="127.0.0.1:$PORT"
start_server g "$WORK/g.bundle"
export ASTROCONV_TARGET_GENERALIZED="127.0.0.1:$PORT"
start_server w "$WORK/w.bundle"
export ASTROCONV_TARGET_WOK="127.0.0.1:$PORT"
export ASTROCONV_SOURCE="$SRC" ASTROCONV_BIN="$BIN"

# A copy of the package's sources, so that the build writes nothing into the source tree.
mkdir -p "$WORK/src/client"
cp -r "$SRC/proto" "$WORK/src/proto"
cp -r "$SRC/client/python" "$WORK/src/client/python"
cp "$SRC/client/map_style.txt" "$WORK/src/client/"
rm -rf "$WORK/src/client/python/astroconv" "$WORK/src/client/python/build" "$WORK/src/client/python/"*.egg-info "$WORK/src/client/python/astroconv_client/map_style.txt"
"$PY" -m venv --system-site-packages "$WORK/venv"
VPY="$WORK/venv/bin/python"
"$VPY" -m pip install --no-build-isolation --no-index "$WORK/src/client/python" >"$WORK/install.log" 2>&1
check "pip install into a fresh venv" grep -q "Successfully installed astroconv-client" "$WORK/install.log"
check "the package and its stubs import from the venv, not the source" "$VPY" -c "
import sys, astroconv_client, astroconv.v1.convergence_pb2 as pb
assert astroconv_client.__file__.startswith(sys.prefix), astroconv_client.__file__
assert pb.__file__.startswith(sys.prefix), pb.__file__"
"$VPY" -m pip wheel --no-deps --no-build-isolation --no-index -w "$WORK/wheels" "$WORK/src/client/python" >"$WORK/wheel.log" 2>&1
check "a wheel builds, with the generated stubs in it" "$VPY" -c "
import glob, sys, zipfile
w = glob.glob(sys.argv[1] + '/astroconv_client-1.0.0-*.whl')
assert len(w) == 1, w
names = zipfile.ZipFile(w[0]).namelist()
for n in ('astroconv/v1/convergence_pb2.py', 'astroconv/v1/convergence_pb2_grpc.py', 'astroconv_client/_stubs.py', 'astroconv_client/py.typed', 'astroconv_client/map_style.txt'):
    assert n in names, n" "$WORK/wheels"

# The package's own suite, from outside the source tree (the installed package is what runs).
code=0
(cd "$WORK" && "$VPY" -m pytest -q -p no:cacheprovider "$SRC/client/python/tests" >"$WORK/pytest.log" 2>&1) || code=$?
check "the package's pytest suite passes ($(tail -1 "$WORK/pytest.log"))" [ "$code" -eq 0 ]
if [ "$code" -ne 0 ]; then cat "$WORK/pytest.log"; fi

# A stale install is caught: stubs recorded for another proto fail test_stubs_are_current.
SITE=$("$VPY" -c "import astroconv_client, os; print(os.path.dirname(astroconv_client.__file__))")
cp "$SITE/_stubs.py" "$WORK/stubs.bak"
sed -i 's/PROTO_SHA256 = "[0-9a-f]*"/PROTO_SHA256 = "0"/' "$SITE/_stubs.py"
code=0
(cd "$WORK" && "$VPY" -m pytest -q -p no:cacheprovider "$SRC/client/python/tests" -k stubs_are_current >"$WORK/stale.log" 2>&1) || code=$?
check "stale stubs fail the suite (exit $code)" [ "$code" -eq 1 ]
check "and say so" grep -q "older than" "$WORK/stale.log"
cp "$WORK/stubs.bak" "$SITE/_stubs.py"

# The README's Python example, as written there.
sed -n '/<!-- python-example/,/<!-- end python-example/p' "$SRC/README.md" | sed '1,2d;$d' | sed '$d' >"$WORK/example.py"
check "the README's example is there" grep -q "ac.Client" "$WORK/example.py"
(cd "$WORK" && "$VPY" example.py >"$WORK/example.out" 2>&1)
check "the README's example runs and prints the rate" grep -q "^predicted rate 0\.[0-9]*; robots predicted stuck" "$WORK/example.out"
check "and draws its map" [ "$(stat -c %s "$WORK/prediction-map.png")" -gt 20000 ]
"$VPY" "$SRC/client/python/examples/planner_loop.py" --target "$ASTROCONV_TARGET" --threshold 0.0 --rounds 2 --candidates 3 >"$WORK/loop.txt"
check "the planner-loop example finds a candidate" [ "$(tail -1 "$WORK/loop.txt" | "$PY" -c "import json,sys; d=json.load(sys.stdin); print(d['found'], d['best']['robots'])")" = "True 487" ]
summary
