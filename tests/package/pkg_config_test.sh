#!/usr/bin/env bash
# package.pkg_config: compiles and runs the consumer (tests/package/consumer) with nothing
# but `pkg-config --cflags --libs dvio` from the installed prefix.
# Usage: pkg_config_test.sh PREFIX CONSUMER_DIR WORK_DIR CXX
set -euo pipefail
prefix=$1 src=$2 work=$3 cxx=$4
mkdir -p "$work"
pc=$(find "$prefix" -name dvio.pc -path "*pkgconfig*" | head -1)
[ -n "$pc" ] || { echo "no dvio.pc under $prefix"; exit 1; }
export PKG_CONFIG_PATH=$(dirname "$pc")
echo "dvio $(pkg-config --modversion dvio) from $pc"
flags=$(pkg-config --cflags dvio)
libs=$(pkg-config --libs dvio)
echo "cflags: $flags"
echo "libs: $libs"
# shellcheck disable=SC2086
"$cxx" $flags -I"$src" "$src/consumer.cc" -o "$work/consumer" $libs
"$work/consumer"
