#!/usr/bin/env bash
# The C++ sources in .clang-format's style (Google, 100 columns):
#   scripts/format.sh          reformats every tracked .h and .cc in place;
#   scripts/format.sh --check  changes nothing and fails, listing the files, if any differs (CI).
set -euo pipefail
cd "$(dirname "$0")/.."
CLANG_FORMAT=${CLANG_FORMAT:-$(command -v clang-format || command -v clang-format-14)}
mapfile -t files < <(git ls-files '*.h' '*.cc')
if [ "${1:-}" = "--check" ]; then
  bad=()
  for f in "${files[@]}"; do
    "$CLANG_FORMAT" --dry-run -Werror "$f" > /dev/null 2>&1 || bad+=("$f")
  done
  if [ ${#bad[@]} -gt 0 ]; then
    printf 'format: not in .clang-format style (run scripts/format.sh): %s\n' "${bad[@]}"
    exit 1
  fi
  echo "format: ${#files[@]} files in style"
  exit 0
fi
"$CLANG_FORMAT" -i "${files[@]}"
echo "format: ${#files[@]} files formatted"
