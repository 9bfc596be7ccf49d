#!/bin/sh
# Checks that a program using only the runtime (docs/examples/engine.c),
# linked statically against libctd.a, pulls in none of the layers above it:
# no generator, quadrature, zonal, physics, thread or exporter code.  Prints
# the libctd objects it linked and its text size.
# Usage: check-engine.sh CC LIBCTD_A OUT  (run from the repository root)
set -eu
CC=$1; LIB=$2; OUT=$3
mkdir -p "$(dirname "$OUT")"
# No -lpthread: a reference to pthread_create would fail the link.
$CC -std=c99 -pedantic -Wall -Wextra -Werror -O2 -Isrc -o "$OUT" docs/examples/engine.c "$LIB" -lm \
    -Wl,-Map="$OUT.map"
# The link map names every archive member pulled in: "LIB(member.o)".
objs=$(grep -o "libctd\.a([a-z_0-9]*\.o)" "$OUT.map" | sed 's/.*(\(.*\))/\1/' | sort -u | tr '\n' ' ')
echo "engine: libctd objects linked: $objs"
# The runtime's objects are those of src/runtime/*.c.
runtime=$(for f in src/runtime/*.c; do basename "$f" .c; done | sed 's/$/.o/' | tr '\n' ' ')
bad=0
for o in $objs; do
    case " $runtime " in
    *" $o "*) ;;
    *) echo "engine: FAIL: links $o, which is not a runtime object"; bad=1 ;;
    esac
done
syms=$(nm "$OUT" | awk '{print $NF}')
for s in pthread_create ctd_generate ctd_g1_direct ctd_g1_lambda ctd_sigma_rel2 ctd_conv_direct \
         ctd_conv_fit ctd__quad_gk ctd__gauss_legendre ctd__zonal_project ctd__parallel_for; do
    if echo "$syms" | grep -qx "$s"; then
        echo "engine: FAIL: symbol $s is linked"
        bad=1
    fi
done
if echo "$syms" | grep -q '^ctdexp_\|^H5\|^exr_'; then
    echo "engine: FAIL: exporter code is linked"
    bad=1
fi
size "$OUT" | awk 'NR == 2 { printf "engine: text %d bytes, data %d, bss %d (size %s)\n", $1, $2, $3, $6 }'
[ $bad -eq 0 ] || exit 1
echo "engine: runtime only: ok"
