#!/usr/bin/env bash
# Fetch a stock Debian kernel (with vcan, can, can-raw as modules) for the vcan test VM.
#
# The host kernel of our build machines has no CAN (see docs/ENVIRONMENT.md), so the HIL tests
# boot this kernel under QEMU with virtme-ng. Nothing is installed into /: the package is unpacked
# with `dpkg -x` into a cache folder, and modules.dep is generated there so `modprobe` works in
# the guest (virtme-ng links <cache>/lib/modules/<kver> into the guest's /lib/modules).
#
# Usage: scripts/vm/fetch-kernel.sh [--refresh] [--quiet]
#   prints the path of the vmlinuz on stdout.
#   --refresh  ask apt for the current linux-image-6.1.0-NN-amd64 even if a kernel is cached.
# Env: PCW_VM_CACHE (default <repo>/.cache/vm-kernel).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
cache=${PCW_VM_CACHE:-$repo/.cache/vm-kernel}
refresh=0
quiet=0
for arg in "$@"; do
  case $arg in
    --refresh) refresh=1 ;;
    --quiet) quiet=1 ;;
    -h|--help) sed -n '2,13p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fetch-kernel.sh: unknown argument '$arg' (try --help)" >&2; exit 2 ;;
  esac
done
log() { if [ "$quiet" = 0 ]; then echo "fetch-kernel: $*" >&2; fi; }

# The stamp names the unpacked package; it is written last, so a half-finished unpack is redone.
stamp=$cache/.package
cached_vmlinuz() {
  [ -f "$stamp" ] || return 1
  local kver
  kver=$(sed -n 's/^kver=//p' "$stamp")
  [ -n "$kver" ] && [ -f "$cache/boot/vmlinuz-$kver" ] && [ -f "$cache/lib/modules/$kver/modules.dep" ] \
    || return 1
  echo "$cache/boot/vmlinuz-$kver"
}

if [ "$refresh" = 0 ] && path=$(cached_vmlinuz); then
  echo "$path"
  exit 0
fi

for tool in apt-cache apt-get dpkg depmod; do
  command -v "$tool" >/dev/null || { echo "fetch-kernel.sh: '$tool' not found (install apt, kmod)" >&2; exit 1; }
done

# linux-image-amd64 is the metapackage; its dependency names the current image package.
current_pkg() {
  # apt-cache fails for an unknown package: not an error here (pipefail is on).
  { apt-cache depends linux-image-amd64 2>/dev/null || true; } \
    | sed -n 's/^ *Depends: \(linux-image-[0-9][^ ]*-amd64\)$/\1/p' | sed -n 1p
}
pkg=$(current_pkg)
if [ -z "$pkg" ] && [ "$(id -u)" = 0 ]; then
  log "apt does not know linux-image-amd64 yet: apt-get update"
  apt-get update -q >&2 || true
  pkg=$(current_pkg)
fi
if [ -z "$pkg" ]; then
  echo "fetch-kernel.sh: apt does not know linux-image-amd64; run 'apt-get update' (Debian sources needed)" >&2
  exit 1
fi
kver=${pkg#linux-image-}

if path=$(cached_vmlinuz) && grep -qx "package=$pkg" "$stamp"; then
  log "$pkg already unpacked"
  echo "$path"
  exit 0
fi

log "downloading $pkg"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# apt drops privileges to _apt for downloads; a world-writable folder avoids its warning.
chmod 0777 "$tmp"
(cd "$tmp" && apt-get download -q "$pkg" >&2)
deb=$(ls "$tmp"/*.deb)

log "unpacking into $cache"
rm -rf "$cache"
mkdir -p "$cache"
dpkg -x "$deb" "$cache"
# Debian 12 ships /lib/modules; later releases /usr/lib/modules. virtme-ng looks for lib/modules
# next to boot/, so point one at the other when needed.
if [ ! -d "$cache/lib/modules" ] && [ -d "$cache/usr/lib/modules" ]; then
  mkdir -p "$cache/lib" && ln -s ../usr/lib/modules "$cache/lib/modules"
fi
depmod -a -b "$cache" "$kver"
for mod in can can-raw vcan; do
  if [ -z "$(find "$cache/lib/modules/$kver" -name "$mod.ko*" -print -quit)" ]; then
    echo "fetch-kernel.sh: $pkg has no $mod module" >&2
    exit 1
  fi
done
printf 'package=%s\nkver=%s\ndeb=%s\n' "$pkg" "$kver" "$(basename "$deb")" >"$stamp"
log "ready: $cache/boot/vmlinuz-$kver"
echo "$cache/boot/vmlinuz-$kver"
