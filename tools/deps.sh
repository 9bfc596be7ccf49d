#!/bin/sh
# Installs the Debian packages ctd needs, only those missing.  Needs root
# (or sudo) when something is missing; does nothing when all are present.
set -e
PKGS="build-essential clang libclang-rt-14-dev pkg-config libopenexr-dev openexr \
libhdf5-dev hdf5-tools libcmocka-dev python3 python3-numpy python3-pytest \
python3-h5py python3-mpmath python3-scipy python3-matplotlib python3-venv python3-pip"
missing=""
for p in $PKGS; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
echo "deps: installing$missing"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends $missing
