#!/usr/bin/env bash
# Fails when a tracked C++ file differs from what clang-format makes of it with
# the repository's .clang-format (prints the files and the first lines of the diff).
#   usage: scripts/check_format.sh   (scripts/check_format.sh --fix rewrites them)
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v clang-format >/dev/null || { echo "check_format: clang-format is missing (scripts/setup.sh installs it)" >&2; exit 1; }
mapfile -t files < <(git ls-files '*.cc' '*.h' '*.cpp' '*.hpp')
if [[ ${1:-} == --fix ]]; then
  clang-format -i "${files[@]}"
  exit 0
fi
# One clang-format process per 40 files, two at a time (a process per file
# spent most of a minute starting up); only when that finds a difference is
# each file checked on its own, to name it and show its diff.
if printf '%s\0' "${files[@]}" | xargs -0 -n 40 -P 2 clang-format --dry-run -Werror >/dev/null 2>&1; then
  echo "check_format: ${#files[@]} files formatted"
  exit 0
fi
bad=0
for f in "${files[@]}"; do
  if ! clang-format --dry-run -Werror "$f" >/dev/null 2>&1; then
    echo "check_format: $f is not formatted:" >&2
    diff -u "$f" <(clang-format "$f") | head -20 >&2 || true
    bad=$((bad + 1))
  fi
done
if ((bad)); then
  echo "check_format: $bad file(s) differ from .clang-format; run scripts/check_format.sh --fix" >&2
  exit 1
fi
# The batch failed but no single file does: clang-format itself failed.
echo "check_format: clang-format failed on a batch of files, though each file alone passes" >&2
exit 1
