#!/usr/bin/env bash
# What a fresh machine pays for `make test`: for each commit given, clone it into a temporary
# folder, purge the package caches (pip's and uv's; a clone has no target/ and no .venv, and the
# project's own uv cache is inside it), time `make test` there, report the wall time, what came
# over the network, what the setup leaves on disk, and how long each phase took, then delete the
# clone and purge the caches again. ~/.cargo/registry is kept: every commit compared uses the
# same crates and cargo shares them between checkouts, as a developer's machine does.
#
#   benchmarks/bench_setup.sh e4410fa HEAD     # old, then new; name them again to alternate
#   TARGET=eval benchmarks/bench_setup.sh HEAD # another target of the Makefile
#
# Each run takes 10-15 minutes on 2 cores and needs up to 13 GB of disk while it runs. Network
# bytes are the machine's (every interface but lo, /proc/net/dev) over the run, so traffic of
# other work running beside it counts too. The log of each run is kept as /tmp/bench_setup.<commit>.log
# (`$0 --phases LOG` prints its phases again).
set -euo pipefail

ROOT=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
[ $# -gt 0 ] || { echo "usage: $0 COMMIT [COMMIT...] | $0 --phases LOG" >&2; exit 2; }

TARGET=${TARGET:-test}
purge_caches() { rm -rf "$(python3 -m pip cache dir)" "${XDG_CACHE_HOME:-$HOME/.cache}/uv"; }
rx_bytes() { awk -F'[: ]+' 'NR > 2 && $2 != "lo" { s += $3 } END { printf "%.0f", s }' /proc/net/dev; }

# The phases of `make test` in the order they run, each from the first log line matching its
# pattern (every line carries the time it was printed) to the next phase's, the last to the log's
# end. The two Makefiles compared print the same commands for each; the installs of `make setup`
# and `make setup-lint` fall in "training stack".
PHASES=(
  "venvs (and uv):-m venv"
  "training stack:make: installing the training stack"
  "clippy:cargo clippy"
  "ruff and stubtest:ruff check"
  "cargo test:cargo test"
  "pytest:-m pytest\$"
  ".venv-rllib:-m venv .venv-rllib"
  "RLlib tests:pytest tests/rllib"
)

phases() {
  local log=$1 prev="" name="" at
  for phase in "${PHASES[@]}"; do
    at=$(grep -m1 -E -- "${phase#*:}" "$log" | cut -d' ' -f1 || true)
    [ -n "$at" ] || continue
    [ -n "$prev" ] && printf '   %5d s  %s\n' $((at - prev)) "$name"
    prev=$at name=${phase%%:*}
  done
  [ -n "$prev" ] && printf '   %5d s  %s\n' $(($(tail -1 "$log" | cut -d' ' -f1) - prev)) "$name"
  grep -E "^[0-9]+ =* ?[0-9]+ (passed|failed).* in [0-9.]+s" "$log" | cut -d' ' -f2- | sed 's/^/   pytest: /'
  grep -E "test result: FAILED" "$log" | sed 's/^/   cargo: /' || true
}

if [ "$1" = --phases ]; then phases "$2"; exit; fi

for rev in "$@"; do
  commit=$(git -C "$ROOT" rev-parse --short "$rev")
  work=$(mktemp -d "${TMPDIR:-/tmp}/bench_setup.XXXXXX")
  log="/tmp/bench_setup.$commit.log"
  git clone --quiet "$ROOT" "$work/clone"
  git -C "$work/clone" checkout --quiet --detach "$commit"
  purge_caches
  echo "== $commit: make $TARGET in a fresh clone, pip and uv caches purged; $(uptime)"
  rx0=$(rx_bytes)
  start=$(date +%s)
  set +e
  (cd "$work/clone" && make "$TARGET" 2>&1) | while IFS= read -r line; do printf '%(%s)T %s\n' -1 "$line"; done > "$log"
  rc=${PIPESTATUS[0]}
  set -e
  end=$(date +%s)
  rx1=$(rx_bytes)
  echo "   exit $rc, wall $((end - start)) s, downloaded $(( (rx1 - rx0) / 1000000 )) MB; $(uptime)"
  phases "$log"
  dirs=()
  for d in .venv .venv-rllib .cache; do [ -e "$work/clone/$d" ] && dirs+=("$work/clone/$d"); done
  (cd "$work/clone" && du -sh --total "${dirs[@]#"$work/clone/"}") | sed 's/^/   du: /'
  rm -rf "$work"
  purge_caches
done
