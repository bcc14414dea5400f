#!/usr/bin/env bash
# The unit and server tests built with ThreadSanitizer (into build-tsan/) and run: the
# evaluator's helper threads, the CLI's thread pools, the server's worker pool, reloads and
# shutdown under concurrent calls. Debian's gRPC and Abseil are not built with TSan, so races
# TSan cannot see through their synchronization are suppressed by library
# (tests/tsan.supp says which and why); any report in astroconv's own code fails the run.
#   scripts/tsan.sh      (~15 min on 2 cores from scratch: the build, then ~4 min of tests)
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DASTROCONV_TSAN=ON \
  -DASTROCONV_BUILD_BENCHMARKS=OFF -DASTROCONV_WERROR="${ASTROCONV_WERROR:-OFF}" > /dev/null
cmake --build build-tsan --target astroconv_unit_tests astroconv_server_tests
export TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/tests/tsan.supp ${TSAN_OPTIONS:-}"
status=0
build-tsan/bin/astroconv_unit_tests --gtest_brief=1 || status=$?
# One server test is left out: it checks how calls that expire while queued are counted, which
# depends on the timing TSan's slowdown changes (it runs in the normal suite).
if [ "$status" -eq 0 ]; then
  build-tsan/bin/astroconv_server_tests --gtest_brief=1 \
    --gtest_filter=-ServerTest.CallsThatExpireInTheQueueAreCountedAsTheirCallersSawThem || status=$?
fi
echo "tsan: exit $status"
exit "$status"
