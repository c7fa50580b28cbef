#!/usr/bin/env bash
# Checks the library's dependency direction (docs/ARCHITECTURE.md): a stage includes only the
# stages before it in the data flow, never after; only draw includes Cairo; no library file
# includes OpenGL; installed headers include no private one; every library include is written
# <vdbhatch/STAGE/Name.h>. Prints each violation and exits 1 if there is any. Run by ctest.
# usage: scripts/check_layers.sh [SOURCE_DIR]
set -euo pipefail
cd "${1:-$(dirname "$0")/..}"
# Rank of each stage; a file may include a stage of lower or equal rank. io and geometry are
# siblings' elders: geometry may read io, io never geometry.
declare -A rank=([top]=0 [util]=1 [io]=2 [geometry]=3 [hierarchy]=4 [trace]=5 [draw]=6)
private=(util/Json.h util/LittleEndian.h)
bad=0
say() { echo "layers: $*"; bad=1; }
stageOf() {  # vdbhatch/io/Nrrd.h -> io, vdbhatch/Error.h -> top
    local rel=${1#vdbhatch/}
    [[ $rel == */* ]] && echo "${rel%%/*}" || echo top
}
while IFS= read -r file; do
    from=$(stageOf "$file")
    [[ -n ${rank[$from]:-} ]] || { say "$file: in no known stage folder"; continue; }
    while IFS= read -r line; do
        [[ -z $line ]] && continue
        n=${line%%:*}
        inc=${line#*:}
        if [[ $inc =~ ^#include\ *\"([^\"]*)\" ]]; then
            say "$file:$n: library includes are written <vdbhatch/STAGE/Name.h>, not \"${BASH_REMATCH[1]}\""
        elif [[ $inc =~ ^#include\ *\<vdbhatch/([^\>]*)\> ]]; then
            target=vdbhatch/${BASH_REMATCH[1]}
            to=$(stageOf "$target")
            [[ -n ${rank[$to]:-} ]] || { say "$file:$n: includes $target, in no stage"; continue; }
            if ((rank[$to] > rank[$from])); then
                say "$file:$n: $from must not include $to ($target)"
            fi
            if [[ $file == *.h ]]; then
                for p in "${private[@]}"; do
                    [[ ${BASH_REMATCH[1]} == "$p" && " ${private[*]} " != *" ${file#vdbhatch/} "* ]] &&
                        say "$file:$n: an installed header includes the private $p"
                done
            fi
        elif [[ $inc =~ ^#include\ *\<cairo && $from != draw ]]; then
            say "$file:$n: only draw links Cairo"
        elif [[ $inc =~ ^#include\ *\<(GL|EGL|GLFW|glad|epoxy)/ ]]; then
            say "$file:$n: only the viewer includes OpenGL"
        fi
    done < <(grep -n '^#include' "$file" | grep -v '^[0-9]*:#include *<[a-z_]*>$' || true)
done < <(find vdbhatch -name '*.h' -o -name '*.cc' | sort)
((bad == 0)) && echo "layers: every include points up the data flow"
exit $bad
