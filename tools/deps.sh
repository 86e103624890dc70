#!/bin/sh
# Checks the Debian packages the build needs; installs the missing ones once
# when run as root, otherwise prints the exact command and fails.
# Usage: tools/deps.sh STAMPFILE PACKAGE...
set -u
stamp=$1; shift
# make -j runs one of these per module at once, and two apt-gets at once fail
# on dpkg's lock: take one lock of our own for the whole check-and-install
# (flock is in util-linux, essential on Debian), and let apt-get itself wait
# for any other apt (unattended-upgrades) instead of failing.
if [ -z "${LIBHMD_DEPS_LOCKED:-}" ] && command -v flock >/dev/null 2>&1; then
    mkdir -p "$(dirname "$stamp")"
    LIBHMD_DEPS_LOCKED=1 exec flock "$(dirname "$stamp")/.deps.lock" sh "$0" "$stamp" "$@"
fi
missing=""
for pkg in "$@"; do
    status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)
    case "$status" in
        *"install ok installed"*) ;;
        *) missing="$missing $pkg" ;;
    esac
done
if [ -n "$missing" ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        echo "libhmd: installing missing Debian packages:$missing"
        export DEBIAN_FRONTEND=noninteractive
        apt="apt-get -o DPkg::Lock::Timeout=600"
        if ! $apt install -y -q $missing; then
            $apt update -q && $apt install -y -q $missing || {
                echo "libhmd: apt-get could not install:$missing" >&2; exit 1; }
        fi
    else
        echo "libhmd: missing Debian packages:$missing" >&2
        echo "libhmd: run:  sudo apt-get install -y$missing" >&2
        exit 1
    fi
fi
mkdir -p "$(dirname "$stamp")" && touch "$stamp"
