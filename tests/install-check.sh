#!/bin/sh
# make install into a scratch DESTDIR, then build the README's API example
# against the installed header, pkg-config file and shared library.
set -eu
build=$1
dest=$(mktemp -d)
trap 'rm -rf "$dest"' EXIT
make --no-print-directory -s install BUILD="$build" DESTDIR="$dest" PREFIX=/usr >/dev/null
for f in usr/lib/libhmd.so.0 usr/lib/libhmd.a usr/include/hmd/hmd.h usr/lib/pkgconfig/hmd.pc \
         usr/bin/hmd-replay usr/bin/hmd-synth usr/lib/udev/rules.d/70-hmd.rules; do
    [ -e "$dest/$f" ] || { echo "install-check: $f was not installed"; exit 1; }
done
soname=$(objdump -p "$dest/usr/lib/libhmd.so.0" | awk '/SONAME/ { print $2 }')
[ "$soname" = libhmd.so.0 ] || { echo "install-check: SONAME is '$soname'"; exit 1; }
for id in 0bb4:2c87 28de:2000 0bb4:0309 28de:2300 28de:2101 28de:2102; do
    v=${id%:*}; p=${id#*:}
    grep -q "idVendor}==\"$v\", ATTRS{idProduct}==\"$p\", TAG+=\"uaccess\"" \
        "$dest/usr/lib/udev/rules.d/70-hmd.rules" || { echo "install-check: udev rule for $id missing"; exit 1; }
done
# The README's example, extracted from between its first ```c fence pair.
awk '/^```c$/ { on = 1; next } /^```$/ { if (on) exit } on' README.md > "$dest/example.c"
PKG_CONFIG_SYSROOT_DIR="$dest" PKG_CONFIG_LIBDIR="$dest/usr/lib/pkgconfig" \
    cc -std=c11 -Wall -Wextra -Werror "$dest/example.c" -o "$dest/example" \
    $(PKG_CONFIG_SYSROOT_DIR="$dest" PKG_CONFIG_LIBDIR="$dest/usr/lib/pkgconfig:/usr/lib/x86_64-linux-gnu/pkgconfig:/usr/share/pkgconfig" pkg-config --cflags --libs hmd)
LD_LIBRARY_PATH="$dest/usr/lib" "$dest/example" /nonexistent.pcap 2>"$dest/err" && { echo "install-check: example accepted a missing file"; exit 1; }
grep -q nonexistent.pcap "$dest/err" || { echo "install-check: example's error does not name the file"; cat "$dest/err"; exit 1; }
echo "install-check: 1 passed, 0 failed"
