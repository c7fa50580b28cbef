#!/usr/bin/env bash
# Formats every C++ file of the project with clang-format (.clang-format at the top).
# usage: scripts/format.sh          rewrite the files in place
#        scripts/format.sh --check  change nothing; list the files that differ and exit 1 if any
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-format >/dev/null || { echo "format: clang-format is not installed (apt-get install clang-format)" >&2; exit 2; }
mapfile -t files < <(git ls-files '*.h' '*.cc')
if [[ ${1:-} == --check ]]; then
    differ=()
    for f in "${files[@]}"; do
        clang-format --style=file "$f" | cmp -s - "$f" || differ+=("$f")
    done
    if ((${#differ[@]})); then
        printf 'format: %s differs from .clang-format (run scripts/format.sh)\n' "${differ[@]}" >&2
        exit 1
    fi
    echo "format: ${#files[@]} files match .clang-format"
else
    clang-format --style=file -i "${files[@]}"
fi
