#!/usr/bin/env bash
# Installs the device library's C ABI under PREFIX: lib/libtendon_device.so
# and .a, include/tendon_device.h (and the C++ wrapper tendon_device.hpp),
# lib/pkgconfig/tendon_device.pc. Then
#   PKG_CONFIG_PATH=PREFIX/lib/pkgconfig pkg-config --cflags --libs tendon_device
#
# Usage: bindings/c/install.sh PREFIX            builds with the `ffi` profile
#        bindings/c/install.sh --from DIR PREFIX takes the libraries already in DIR
#                                                (e.g. target/debug, as CI does)
# The `ffi` profile is the release profile with panic = "unwind", so that the
# library's panic boundary works (see Cargo.toml).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
from=""
if [[ "${1:-}" == "--from" ]]; then
  from="$(cd "$2" && pwd)"
  shift 2
fi
if [[ $# -ne 1 ]]; then
  echo "usage: $0 [--from DIR] PREFIX" >&2
  exit 2
fi
mkdir -p "$1"
prefix="$(cd "$1" && pwd)"
if [[ -z "$from" ]]; then
  (cd "$root" && cargo build --profile ffi -p tendon-device-c)
  from="${CARGO_TARGET_DIR:-$root/target}/ffi"
fi
for f in libtendon_device.so libtendon_device.a; do
  [[ -f "$from/$f" ]] || { echo "$0: $from/$f is missing (cargo build -p tendon-device-c)" >&2; exit 1; }
done
version="$(sed -n 's/^version = "\(.*\)"/\1/p' "$root/Cargo.toml" | head -1)"
# What a static link needs besides the archive (rustc's native-static-libs
# for this target, as of Rust 1.9x on Linux).
native="-lgcc_s -lutil -lrt -lpthread -lm -ldl -lc"
install -d "$prefix/lib/pkgconfig" "$prefix/include"
install -m 0755 "$from/libtendon_device.so" "$prefix/lib/"
install -m 0644 "$from/libtendon_device.a" "$prefix/lib/"
install -m 0644 "$here/include/tendon_device.h" "$root/bindings/cpp/include/tendon_device.hpp" "$prefix/include/"
sed -e "s|@PREFIX@|$prefix|" -e "s|@VERSION@|$version|" -e "s|@NATIVE_LIBS@|$native|" \
  "$here/tendon_device.pc.in" > "$prefix/lib/pkgconfig/tendon_device.pc"
echo "installed tendon_device $version under $prefix"
