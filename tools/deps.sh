#!/bin/sh
# Installs the Debian packages ctd needs, only those missing.  Needs root
# (or sudo) when something is missing; does nothing when all are present.
# Where it cannot install (no dpkg-query or apt-get, not root and no
# sudo, or apt-get fails) it says what it could not do and exits 0, so that
# `make test` goes on and builds with what is there: the Makefile finds
# OpenEXR and HDF5 through pkg-config and leaves out what is missing.
PKGS="build-essential clang libclang-rt-14-dev pkg-config libopenexr-dev openexr \
libhdf5-dev hdf5-tools libcmocka-dev python3 python3-numpy python3-pytest \
python3-h5py python3-mpmath python3-scipy python3-matplotlib python3-venv python3-pip"
if ! command -v dpkg-query >/dev/null 2>&1 || ! command -v apt-get >/dev/null 2>&1; then
    echo "deps: not a Debian system (no dpkg-query/apt-get): nothing installed. ctd needs a" \
         "C99 compiler, cmocka, pkg-config, OpenEXR (OpenEXRCore) and HDF5 (optional, for" \
         "ctdgen's exports), Python 3 with numpy, scipy, mpmath, h5py and pytest (tests)."
    exit 0
fi
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
    # sudo may ask for a password only when someone can type it
    if command -v sudo >/dev/null 2>&1 && { sudo -n true 2>/dev/null || [ -t 0 ]; }; then
        SUDO="sudo"
    else
        echo "deps: missing$missing; not root and no usable sudo: not installed" \
             "(building with what is there)"
        exit 0
    fi
fi
echo "deps: installing$missing"
export DEBIAN_FRONTEND=noninteractive
if ! { $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends $missing; }; then
    echo "deps: apt-get failed: building with what is there"
fi
exit 0
