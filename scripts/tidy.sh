#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy at the top) over every .cc of the library, the tools and the
# viewer, with the compile commands of BUILD_DIR. Build BUILD_DIR first: the viewer includes a
# generated header (its embedded shaders). Two files go to each clang-tidy process, one process
# per core. Prints the findings and exits 1 if there is any. Installs nothing.
# usage: scripts/tidy.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
command -v clang-tidy >/dev/null || { echo "tidy: clang-tidy is not installed (apt-get install clang-tidy)" >&2; exit 2; }
[[ -f $build/compile_commands.json ]] || { echo "tidy: no $build/compile_commands.json (configure and build $build first)" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
mkdir "$out/parts"
# Each process writes its own file, so parallel findings do not interleave. Compiler warnings
# are the strict build's to report (g++), so -Wno-error keeps a -Werror build's flags from turning
# clang's own warnings into findings here. The exit status of clang-tidy is not used: the
# findings are what counts. Its stderr ("N warnings generated") is dropped.
git ls-files 'vdbhatch/*.cc' 'tools/*.cc' 'viewer/*.cc' |
    xargs -P"$(nproc)" -n2 sh -c 'clang-tidy -p "$0" --quiet --extra-arg=-Wno-error "$@" >"$(mktemp -p "'"$out/parts"'")" 2>/dev/null || true' "$build"
cat "$out"/parts/* >"$out/all.txt"
# A finding in a header shows once for each file that includes it; count it once.
findings=$( { grep ': \(warning\|error\): ' "$out/all.txt" || true; } | sort -u | wc -l)
if ((findings)); then
    cat "$out/all.txt"
    echo "tidy: $findings finding(s)" >&2
    exit 1
fi
echo "tidy: no findings"
