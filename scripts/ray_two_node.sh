#!/usr/bin/env bash
# A two-node Ray cluster on this machine (a head and a worker node of one CPU each, as on two
# machines), a small evaluation through RayBackend(address=HEAD) compared bit for bit with the
# local backend, then both nodes stopped. See docs/ray.md.
#
#   scripts/ray_two_node.sh            # PYTHON=.venv/bin/python and PORT=6390 by default
#
# The nodes run with --block in the background and are stopped by their own process ids (not
# `ray stop`, which would stop every Ray instance on the machine).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY="${PYTHON:-$ROOT/.venv/bin/python}"
[ -x "$PY" ] || PY="$(command -v python3)"
RAY="$(dirname "$PY")/ray"
[ -x "$RAY" ] || RAY="$(command -v ray)"
PORT="${PORT:-6390}"
HEAD="127.0.0.1:$PORT"
# The nodes' workers import morphenv: this checkout's, as the driver does.
export PYTHONPATH="$ROOT${PYTHONPATH:+:$PYTHONPATH}"

pids=()
stop_nodes() {
    for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
    # What `ray stop` would remove: the head's address, which ray.init() would try to join.
    current="${TMPDIR:-/tmp}/ray/ray_current_cluster"
    if [ -f "$current" ] && grep -q ":$PORT\$" "$current"; then rm -f "$current"; fi
    echo "nodes stopped"
}
trap stop_nodes EXIT

wait_for() {  # wait_for NODES: until the cluster at HEAD has NODES live nodes (60 s at most)
    "$PY" - "$HEAD" "$1" <<'PY'
import sys, time
from morphenv.backends.ray import _probe
head, want = sys.argv[1], int(sys.argv[2])
deadline = time.monotonic() + 60
while True:
    try:
        _probe(head, 1)
        import ray
        ray.init(address=head, logging_level="error")
        alive = sum(n["Alive"] for n in ray.nodes())
        ray.shutdown()
        if alive >= want:
            break
    except Exception:
        if time.monotonic() > deadline:
            sys.exit(f"the cluster at {head} did not reach {want} nodes in 60 s")
    time.sleep(0.5)
PY
}

echo "ray start --head --port=$PORT --num-cpus=1"
"$RAY" start --head --port="$PORT" --num-cpus=1 --include-dashboard=false --block >/tmp/ray_two_node_head.$$.log 2>&1 &
pids+=($!)
wait_for 1
echo "ray start --address=$HEAD --num-cpus=1"
"$RAY" start --address="$HEAD" --num-cpus=1 --block >/tmp/ray_two_node_worker.$$.log 2>&1 &
pids+=($!)
wait_for 2

"$PY" - "$HEAD" <<'PY'
import sys, time
import numpy as np
import ray
import morphenv
from morphenv.backends import RayBackend

head = sys.argv[1]
backend = RayBackend(address=head, chunk=50).connect()
nodes = [n for n in ray.nodes() if n["Alive"]]
print(f"connected to {head}: {len(nodes)} nodes, {ray.cluster_resources().get('CPU', 0):g} CPUs")


@ray.remote(num_cpus=1)
def node_of(_):
    time.sleep(0.2)  # two at a time, so both nodes take one
    return ray.get_runtime_context().get_node_id()[:8]


print("nodes running tasks:", sorted(set(ray.get([node_of.remote(i) for i in range(4)]))))
gains = [None, "tuned-mmfac-v0", {"mmfac": {"roll": {"rho1": 0.016}}}]
start = time.perf_counter()
far = morphenv.evaluate_gains("mmfac", gains, "val-v0", backend=backend)
t_far = time.perf_counter() - start
start = time.perf_counter()
local = morphenv.evaluate_gains("mmfac", gains, "val-v0", threads=2)
t_local = time.perf_counter() - start
same = all(np.array_equal(getattr(far, k), getattr(local, k)) for k in ("ase", "atae", "tec", "termination", "steps"))
print(f"{far.episodes} episodes (3 gain sets x val-v0, full length): two-node Ray {t_far:.2f} s, local 2 threads {t_local:.2f} s")
print("mean ATAE per gain set:", " ".join(f"{v:.6f}" for v in far.atae.mean(axis=1)))
print("Ray equals local bit for bit:", same)
backend.close()
sys.exit(0 if same else 1)
PY
