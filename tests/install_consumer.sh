#!/usr/bin/env bash
# Installs the built tree into a temporary prefix, then builds tests/consumer against it: a
# program that runs, and every installed header compiled on its own.
# Usage: install_consumer.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" >/dev/null
mkdir -p "$work/headers"
sources=()
while IFS= read -r header; do
    rel=${header#"$work/prefix/include/"}
    source="$work/headers/$(echo "$rel" | tr '/.' '__').cc"
    echo "#include <$rel>" >"$source"
    sources+=("$source")
done < <(find "$work/prefix/include/vdbhatch" -name '*.h' | sort)
((${#sources[@]} > 20)) || { echo "install_consumer: only ${#sources[@]} headers installed" >&2; exit 1; }
for private in util/Json.h util/LittleEndian.h; do
    [[ ! -e $work/prefix/include/vdbhatch/$private ]] || { echo "install_consumer: private $private installed" >&2; exit 1; }
done
IFS=';' header_list="${sources[*]}"
cmake -S "$src/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" \
      -DCMAKE_BUILD_TYPE=Release "-DHEADER_SOURCES=$header_list" >/dev/null
cmake --build "$work/build" -j"$(nproc)" >/dev/null
LD_LIBRARY_PATH="$work/prefix/lib:${LD_LIBRARY_PATH:-}" "$work/build/consumer"
test -x "$work/prefix/bin/vdb_hatch"
echo "install_consumer: ${#sources[@]} installed headers compile on their own"
