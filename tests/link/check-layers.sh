#!/bin/sh
# Holds the tree to docs/architecture.md: each layer of src/ includes only
# the headers, and calls only the functions, of itself and the layers below
# it.  Usage: check-layers.sh BUILD_DIR  (run from the repository root, after
# the objects are built).
set -eu
B=${1:-build}
bad=0

# Layers, bottom up, and what each may include besides ctd.h and itself.
may_include() {
    case $1 in
    runtime) echo "" ;;
    numerics) echo "" ;;
    physics) echo "numerics" ;;
    generators) echo "runtime numerics physics" ;;
    exporters) echo "" ;;
    cli) echo "exporters" ;;
    esac
}
# ... and whose objects may provide the ctd symbols it uses (the objects of
# exporters and cli are ctdgen's, the rest libctd's).
may_call() {
    case $1 in
    runtime) echo "runtime" ;;
    numerics) echo "numerics" ;;
    physics) echo "physics numerics runtime" ;;
    generators) echo "generators physics numerics runtime" ;;
    exporters) echo "exporters runtime" ;;
    cli) echo "cli exporters generators physics numerics runtime" ;;
    esac
}
LAYERS="runtime numerics physics generators exporters cli"

for l in $LAYERS; do
    ok="$l $(may_include $l)"
    for f in src/$l/*.c src/$l/*.h; do
        [ -e "$f" ] || continue
        for inc in $(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$f"); do
            [ "$inc" = ctd.h ] && continue
            dir=${inc%%/*}
            [ "$dir" = "$inc" ] && { echo "layers: FAIL: $f includes \"$inc\" without its folder"; bad=1; continue; }
            case " $ok " in
            *" $dir "*) ;;
            *) echo "layers: FAIL: $f (layer $l) includes $inc (layer $dir)"; bad=1 ;;
            esac
        done
    done
done

# Which layer defines each ctd symbol.
defs=$(mktemp)
trap 'rm -f "$defs"' EXIT
for l in $LAYERS; do
    for o in "$B"/obj/$l/*.o; do
        [ -e "$o" ] || continue
        nm --defined-only "$o" | awk -v l=$l '$2 ~ /^[TDRB]$/ && $3 ~ /^ctd/ {print $3, l}'
    done
done > "$defs"
for l in $LAYERS; do
    ok=" $(may_call $l) "
    for o in "$B"/obj/$l/*.o; do
        [ -e "$o" ] || continue
        for s in $(nm -u "$o" | awk '$2 ~ /^ctd/ {print $2}'); do
            where=$(awk -v s="$s" '$1 == s {print $2}' "$defs")
            case "$ok" in
            *" $where "*) ;;
            *) echo "layers: FAIL: $o (layer $l) calls $s (layer ${where:-none})"; bad=1 ;;
            esac
        done
    done
done
[ $bad -eq 0 ] || exit 1
echo "layers: every include and call goes to the same layer or one below: ok"
