#!/usr/bin/env bash
# Run a command as root where SocketCAN vcan0/vcan1 exist: directly on a host whose kernel has
# the vcan module, otherwise inside a small QEMU/TCG VM booted with virtme-ng on a stock Debian
# kernel (scripts/vm/fetch-kernel.sh). See scripts/vm/README.md.
#
# Usage: scripts/vm/run.sh [options] "<command>"
#   --vm           always boot the VM (even where the host has vcan)
#   --direct       never boot the VM (fail if the host cannot create vcan0)
#   --timeout S    kill the VM (or the direct command) after S seconds (default 900)
#   --out DIR      where output.log, rc and timing go (default build/vm/run-<pid>)
#   --memory SIZE  guest memory (default 2G)
# The command runs with bash in the repository root, with .venv/bin first on PATH. Its stdout and
# stderr go to DIR/output.log (streamed to this terminal as well), its exit code to DIR/rc, and
# this script exits with that code. Exit codes of its own: 3 = the VM did not boot or the command
# never finished (no rc written), 2 = bad usage.
# Inside, PCW_CAN_CHANNELS holds the channels set up ("vcan0 vcan1"), PCW_HIL_MODE says "vm" or
# "direct", and PCW_VM_OUT is DIR: the one folder the command may write in the VM (the guest sees
# the host's root file system read-only).
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
mode=auto
timeout_s=900
out=
memory=2G
usage() { sed -n '6,18p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case $1 in
    --vm) mode=vm ;;
    --direct) mode=direct ;;
    --timeout) timeout_s=$2; shift ;;
    --out) out=$2; shift ;;
    --memory) memory=$2; shift ;;
    -h|--help) usage; exit 0 ;;
    --) shift; break ;;
    -*) echo "run.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) break ;;
  esac
  shift
done
[ $# -eq 1 ] || { echo "run.sh: expected one command string (try --help)" >&2; exit 2; }
cmd=$1
channels="vcan0 vcan1"

default_out=0
if [ -z "$out" ]; then
  default_out=1
  out=$repo/build/vm/run-$$
  # Keep the last few runs for inspection; build/vm/latest points at the newest.
  { ls -1dt "$repo"/build/vm/run-* 2>/dev/null || true; } | tail -n +6 | xargs -r rm -rf
fi
rm -rf "$out"
mkdir -p "$out"
out=$(cd "$out" && pwd)
log() { echo "run.sh: $*" >&2; }

# Can this host make vcan interfaces itself? An existing vcan0 counts (a CI runner may provide it).
host_has_vcan() {
  local sudo=
  [ "$(id -u)" = 0 ] || sudo="sudo -n"
  command -v ip >/dev/null || return 1
  local ch
  for ch in $channels; do
    if ! ip link show "$ch" >/dev/null 2>&1; then
      $sudo modprobe -q vcan 2>/dev/null || true
      $sudo ip link add dev "$ch" type vcan 2>/dev/null || return 1
    fi
    $sudo ip link set up "$ch" 2>/dev/null || return 1
  done
}

# The part that runs where vcan is: the same script in both modes, so they cannot drift.
guest=$out/guest.sh
cat >"$guest" <<GUEST
#!/usr/bin/env bash
set -uo pipefail
out=$(printf %q "$out")
echo "guest_uptime_at_start_s=\$(cut -d' ' -f1 /proc/uptime)" >>"\$out/timing"
if [ "\${PCW_HIL_MODE:-}" = vm ]; then
  # can-raw is autoloaded on socket() by a modprobe call the kernel makes; load it up front anyway.
  for m in can can_raw vcan; do modprobe "\$m" || { echo "guest: modprobe \$m failed" >&2; echo 3 >"\$out/rc"; exit 3; }; done
  for ch in $channels; do
    ip link add dev "\$ch" type vcan && ip link set up "\$ch" \
      || { echo "guest: cannot create \$ch" >&2; echo 3 >"\$out/rc"; exit 3; }
  done
fi
export PCW_CAN_CHANNELS="$channels"
export PCW_VM_OUT="\$out"
export PATH=$(printf %q "$repo/.venv/bin"):\$PATH
export PYTHONDONTWRITEBYTECODE=1
export HOME=\${HOME:-/tmp}
cd $(printf %q "$repo")
start=\$(date +%s.%N)
bash -c $(printf %q "$cmd") >"\$out/output.log" 2>&1
rc=\$?
end=\$(date +%s.%N)
awk -v a="\$start" -v b="\$end" 'BEGIN { printf "command_wall_s=%.2f\\n", b - a }' >>"\$out/timing"
echo \$rc >"\$out/rc"
exit \$rc
GUEST
chmod +x "$guest"
: >"$out/output.log"

if [ "$mode" = auto ]; then
  if host_has_vcan; then mode=direct; else mode=vm; fi
elif [ "$mode" = direct ] && ! host_has_vcan; then
  log "--direct: this host cannot create $channels (no vcan module, or no root/sudo)"
  exit 3
fi

# Stream output.log to our terminal while the command runs (the VM console is not relied on).
tail -n +1 -F "$out/output.log" 2>/dev/null &
tailer=$!
cleanup() { kill "$tailer" 2>/dev/null || true; wait "$tailer" 2>/dev/null || true; }
trap cleanup EXIT

t0=$(date +%s.%N)
if [ "$mode" = direct ]; then
  log "host has vcan: running directly"
  PCW_HIL_MODE=direct timeout "$timeout_s" bash "$guest" || true
else
  vmlinuz=$("$repo/scripts/vm/fetch-kernel.sh" --quiet)
  vng=$repo/.venv/bin/vng
  [ -x "$vng" ] || { log "$vng missing: run 'make venv' (virtme-ng is a dev extra)"; exit 3; }
  command -v qemu-system-x86_64 >/dev/null || { log "qemu-system-x86_64 missing: run 'make deps'"; exit 3; }
  log "booting the VM ($(basename "$vmlinuz"), TCG; about 20 s to boot, code runs ~20x slower inside)"
  # KVM guests hang before the kernel prints anything on our machines: TCG only.
  PATH=$repo/.venv/bin:$PATH timeout "$timeout_s" "$vng" --disable-kvm -r "$vmlinuz" \
      --cpus 2 --memory "$memory" --rwdir "$out" --cwd "$repo" \
      ${PCW_VM_VNG_ARGS:-} --exec "PCW_HIL_MODE=vm bash $guest" >"$out/vng.log" 2>&1 || true
fi
t1=$(date +%s.%N)
sleep 0.3  # let tail print the last lines
cleanup
trap - EXIT
awk -v a="$t0" -v b="$t1" 'BEGIN { printf "host_wall_s=%.2f\n", b - a }' >>"$out/timing"
echo "mode=$mode" >>"$out/timing"

if [ ! -s "$out/rc" ]; then
  log "FAILED: the command did not finish (mode $mode, timeout ${timeout_s}s); no exit code written."
  if [ "$mode" = vm ]; then
    log "the VM may not have booted; last lines of $out/vng.log:"
    tail -n 20 "$out/vng.log" >&2 || true
  fi
  exit 3
fi
if [ "$default_out" = 1 ]; then ln -sfn "$(basename "$out")" "$repo/build/vm/latest"; fi
rc=$(cat "$out/rc")
log "exit code $rc ($mode, $(tr '\n' ' ' <"$out/timing"))"
exit "$rc"
