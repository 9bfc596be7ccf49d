#!/bin/sh
# Creates the virtual environment the Mitsuba tests and the rendering
# example run in: the system Python 3 (with its numpy, scipy and pytest)
# plus mitsuba from PyPI, pinned.  Idempotent: does nothing when the venv
# already imports the pinned version.  Usage: tools/mitsuba-venv.sh [DIR]
# (default build/venv).  Never installs anything outside DIR.
#
# Why 3.6.4: mitsuba 3.9.1 (drjit 1.5.0) aborts in its LLVM variants on
# this kind of machine with "LLVM ERROR: Cannot select: fmaximum" (libLLVM
# 15 and 16), even on dr.maximum(x, 3.0); 3.6.4 (drjit 1.0.5) works with
# both.  See docs/rendering.md.
#
# Exit status: 0 when the venv is ready; 3 when it cannot be made (no
# network, no venv module): the Mitsuba tests then skip with that message.
MITSUBA_VERSION=3.6.4
DIR=${1:-build/venv}
PY=${PYTHON:-/usr/bin/python3}

if [ -x "$DIR/bin/python" ] && \
   "$DIR/bin/python" -c "import mitsuba, sys; sys.exit(mitsuba.__version__ != '$MITSUBA_VERSION')" \
       2>/dev/null; then
    exit 0
fi
echo "mitsuba-venv: creating $DIR with mitsuba==$MITSUBA_VERSION"
mkdir -p "$(dirname "$DIR")"
if ! "$PY" -m venv --system-site-packages "$DIR"; then
    echo "mitsuba-venv: cannot create a venv with $PY (python3-venv missing?)" >&2
    rm -rf "$DIR"
    exit 3
fi
if ! "$DIR/bin/python" -m pip install -q --disable-pip-version-check \
        "mitsuba==$MITSUBA_VERSION"; then
    echo "mitsuba-venv: pip could not install mitsuba==$MITSUBA_VERSION (network?)" >&2
    rm -rf "$DIR"
    exit 3
fi
"$DIR/bin/python" -c "import mitsuba; print('mitsuba-venv: mitsuba', mitsuba.__version__, 'in $DIR')"
