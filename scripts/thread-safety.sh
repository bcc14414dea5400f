#!/usr/bin/env bash
# Clang's thread-safety analysis over every source file that uses a mutex: each member a mutex
# protects is declared ABSL_GUARDED_BY it (core/base/mutex.h: std::mutex is not annotated, so the
# project wraps it), and clang checks that every access holds it. Reads the compile
# commands of a build (scripts/build.sh) and only parses (-fsyntax-only): ~1 min on 2 cores.
#   scripts/thread-safety.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
python3 - "$BUILD" <<'PY'
import json, shlex, subprocess, sys, concurrent.futures, os, re
build = sys.argv[1]
commands = json.load(open(os.path.join(build, "compile_commands.json")))
files = [c for c in commands if "Mutex" in open(c["file"]).read() or "ABSL_GUARDED_BY" in open(c["file"]).read()
         or any("ABSL_GUARDED_BY" in open(h).read() for h in re.findall(r'#include "((?:core|server|client|cli)/[^"]+\.h)"', open(c["file"]).read()) if os.path.exists(h))]
def check(c):
    args = shlex.split(c["command"])
    args[0] = "clang++"
    # drop the output and GCC-only options
    out, skip = [], False
    for a in args:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT"):
            skip = True
            continue
        if a in ("-c", "-MD") or a.startswith("-march") or a.startswith("-ffp-contract") or a == "-Wno-psabi":
            continue
        out.append(a)
    out += ["-fsyntax-only", "-Wthread-safety", "-Werror=thread-safety", "-Wno-unknown-warning-option"]
    p = subprocess.run(out, cwd=c["directory"], capture_output=True, text=True)
    return c["file"], p.returncode, p.stderr
failed = 0
with concurrent.futures.ThreadPoolExecutor(os.cpu_count()) as ex:
    for f, rc, err in ex.map(check, files):
        if rc != 0:
            failed += 1
            print(err, end="")
print(f"thread-safety: {len(files)} files analysed, {failed} with findings")
sys.exit(1 if failed else 0)
PY
