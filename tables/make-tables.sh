#!/bin/sh
# Generates the default table set into tables/.  Usage: make-tables.sh PATH/TO/ctdgen
# Each file records its own command line in every table's "command" metadata
# (see `ctdgen --info FILE`); tables/README.md lists them.
set -e
CTDGEN=${1:-build/ctdgen}
cd "$(dirname "$0")/.."
for range in default compact; do
    echo "tables: ctdgen --table all --range $range -o tables/ctd-$range.ctd"
    "$CTDGEN" --table all --range "$range" -o "tables/ctd-$range.ctd"
done
