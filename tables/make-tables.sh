#!/bin/sh
# Generates the default table set into tables/.  Usage: make-tables.sh PATH/TO/ctdgen
# Each file records its own command line in every table's "command" metadata
# (see `ctdgen --info FILE`); tables/README.md lists them.
set -e
CTDGEN=${1:-build/ctdgen}
cd "$(dirname "$0")/.."
# f32: the rounding (6e-8 relative) is far below every table's interpolation error,
# and the generators measure that error on the rounded values (docs/accuracy.md).
for range in default compact; do
    echo "tables: ctdgen --table all --range $range --dtype f32 -o tables/ctd-$range.ctd"
    "$CTDGEN" --table all --range "$range" --dtype f32 -o "tables/ctd-$range.ctd"
done
