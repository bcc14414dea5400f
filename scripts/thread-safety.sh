#!/usr/bin/env bash
# Clang's thread-safety analysis over every source file of the build: each member a mutex
# protects is declared ABSL_GUARDED_BY it (core/base/mutex.h: std::mutex is not annotated, so the
# project wraps it), and clang checks that every access holds it. Reads the compile
# commands of a build (scripts/build.sh) and only parses (-fsyntax-only).
#   scripts/thread-safety.sh [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
python3 - "$BUILD" <<'PY'
import json, shlex, subprocess, sys, concurrent.futures, os
build = sys.argv[1]
commands = json.load(open(os.path.join(build, "compile_commands.json")))
# Every translation unit of the project (not the generated protobuf code): a new file that
# takes a lock is analysed without being listed anywhere.
files = [c for c in commands if "/build/" not in c["file"] and "/proto/" not in c["file"]]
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
