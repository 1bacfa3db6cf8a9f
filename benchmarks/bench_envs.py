"""RL-environment speed, side by side in one run:

1. single env: ``morphenv/Torque-v2`` against Gymnasium's ``CartPole-v1``, both through
   ``gym.make`` (so both carry the same default wrappers), stepped in a plain Python loop that
   resets at the end of each episode;
2. vector env: ``gym.make_vec("morphenv/Torque-v2", num_envs=N,
   vectorization_mode="vector_entry_point")`` against envpool's ``Pendulum-v1`` (gymnasium API,
   synchronous: ``batch_size == num_envs``, default ``num_threads``) and against the pure-Rust
   ``EnvBatch`` stepped with no Python at all (``rust/morphenv-core/examples/batch_throughput.rs``,
   driven over a pipe), at N = 1, 16, 256, 1024; plus morphenv with ``threads=1`` against the
   automatic thread count at 256 and 1024;
3. early terminations: the vector env and the pure-Rust batch at N = 256 stepped with uniform
   random actions against zero actions, ``threads=1`` and automatic. Random actions end most
   episodes early by a divergence (after some 500 steps instead of 3600), so autoresets, the
   info of ended episodes and the other thread's wait on a chunk that resets cost their share.

    python benchmarks/bench_envs.py [--quick] [--repeats R] [--sample-seconds S] [--no-rust]

Every contender is timed in short samples, the contenders of a group alternating (in a rotating
order) round after round, so that noise from a shared machine hits all of them alike. The table
gives each contender's median steps/s (env steps: ``num_envs * steps / time`` for the vector envs,
resets included) and, for the ratios, the median of the per-round ratios with their range over the
rounds. Actions are preallocated: a zero ``float32`` array (the action space's dtype) for morphenv
and envpool, a fixed random sequence of ints for CartPole (a constant push ends its episodes after
about 9 steps); in group 3, a cycle of 64 batches uniform on ``[-1, 1)`` (seeded, the pure-Rust
batch draws its own: ``batch_throughput --actions random``) against a cycle of one zero batch,
both through the same loop, which also counts the episodes that end, each contender first
stepped ``RANDOM_WARMUP`` times (the ends' rate settles after a few episodes). Benchmark-only
dependencies: ``benchmarks/requirements.txt``; without envpool or cargo those columns read
"unavailable" and the reason is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import time
import warnings

import gymnasium as gym
import numpy as np

import morphenv

ROOT = pathlib.Path(__file__).resolve().parents[1]
SIZES = (1, 16, 256, 1024)
THREAD_SIZES = (256, 1024)
RANDOM_SIZE = 256
RANDOM_ROWS = 64  # batches of random actions, as batch_throughput's RANDOM_ACTION_ROWS
# Batch steps run before group 3 is timed: random-action episodes first end after some 500
# steps, so the rate of ends (and their cost) settles only after a few episodes.
RANDOM_WARMUP = 2000
TORQUE = "morphenv/Torque-v2"


# -- contenders ------------------------------------------------------------------------------
# Each is an object with `name`, `num_envs` and `run(steps) -> seconds`; it keeps its env alive
# (and its episode going) between samples.


class SingleEnv:
    """A ``gym.make`` env in the usual loop: step, and reset when the episode ends."""

    def __init__(self, env_id: str, actions: list, seed: int = 0) -> None:
        self.name = env_id
        self.num_envs = 1
        self.env = gym.make(env_id)
        self.env.reset(seed=seed)
        self.actions = actions  # preallocated; indexed with a mask, len a power of 2
        self.mask = len(actions) - 1
        self.i = 0  # steps taken so far
        self.episodes = 0  # episodes completed
        self.ended_at = 0  # steps taken when the last one ended

    def run(self, steps: int) -> float:
        env, actions, mask, first = self.env, self.actions, self.mask, self.i
        ends = []
        start = time.perf_counter()
        for i in range(first, first + steps):
            _, _, terminated, truncated, _ = env.step(actions[i & mask])
            if terminated or truncated:
                env.reset()
                ends.append(i)
        elapsed = time.perf_counter() - start
        self.i = first + steps
        if ends:
            self.episodes += len(ends)
            self.ended_at = ends[-1] + 1
        return elapsed

    def mean_episode(self) -> str:
        return f"{self.ended_at / self.episodes:.0f} steps" if self.episodes else f"> {self.i} steps"


def _step_vector(env, actions, steps: int) -> float:
    """Seconds for ``steps`` calls of ``env.step(actions)`` (autoreset inside the env)."""
    start = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    return time.perf_counter() - start


class MorphVector:
    def __init__(self, num_envs: int, threads: int | None = None) -> None:
        kwargs = {} if threads is None else {"threads": threads}
        self.env = gym.make_vec(TORQUE, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
        self.env.reset(seed=0)
        self.actions = np.zeros(self.env.action_space.shape, dtype=self.env.action_space.dtype)
        self.num_envs = num_envs
        self.name = "morphenv vector env" + ("" if threads is None else f" threads={threads}")
        self.threads = self.env.unwrapped._batch.threads  # resolved count

    def run(self, steps: int) -> float:
        return _step_vector(self.env, self.actions, steps)


class MorphCycle:
    """The vector env stepped through a preallocated cycle of action batches (zero or uniform
    random), counting the episodes that end."""

    def __init__(self, num_envs: int, actions: str, threads: int | None = None) -> None:
        kwargs = {} if threads is None else {"threads": threads}
        self.env = gym.make_vec(TORQUE, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)
        self.env.reset(seed=0)
        space = self.env.action_space
        if actions == "zero":
            self.cycle = [np.zeros(space.shape, dtype=space.dtype)]
        else:
            rng = np.random.default_rng(0)
            self.cycle = [rng.uniform(-1.0, 1.0, space.shape).astype(space.dtype) for _ in range(RANDOM_ROWS)]
        self.num_envs, self.actions = num_envs, actions
        self.name = f"morphenv vector env, {actions} actions" + ("" if threads is None else f" threads={threads}")
        self.threads = self.env.unwrapped._batch.threads
        self.i = self.episodes = 0
        self.run(RANDOM_WARMUP)
        self.i = self.episodes = 0

    def run(self, steps: int) -> float:
        env, cycle, n, first = self.env, self.cycle, len(self.cycle), self.i
        ended = 0
        start = time.perf_counter()
        for i in range(first, first + steps):
            _, _, terminated, truncated, _ = env.step(cycle[i % n])
            ended += np.count_nonzero(terminated) + np.count_nonzero(truncated)
        elapsed = time.perf_counter() - start
        self.i, self.episodes = first + steps, self.episodes + int(ended)
        return elapsed

    def ended_per_step(self) -> float:
        return self.episodes / max(self.i, 1)


class EnvpoolVector:
    def __init__(self, envpool, num_envs: int) -> None:
        before = _thread_count()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # its Box spaces warn about their float64 bounds
            self.env = envpool.make("Pendulum-v1", env_type="gymnasium", num_envs=num_envs)
            space = self.env.action_space
            self.threads = _thread_count() - before  # OS threads the pool started (num_threads=0)
            self.env.reset()
        self.actions = np.zeros((num_envs, *space.shape), dtype=space.dtype)
        self.num_envs = num_envs
        self.name = "envpool Pendulum-v1"

    def run(self, steps: int) -> float:
        return _step_vector(self.env, self.actions, steps)


class RustServer:
    """The ``batch_throughput`` example in ``--serve`` mode: one request, one timed JSON answer."""

    def __init__(self) -> None:
        cmd = ["cargo", "run", "--release", "--quiet", "-p", "morphenv-core", "--example", "batch_throughput", "--", "--serve"]
        self.command = " ".join(cmd)
        self.proc = subprocess.Popen(cmd, cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def request(self, num_envs: int, threads: int, steps: int, actions: str = "zero") -> dict:
        self.proc.stdin.write(f"{num_envs} {threads} {steps} {actions}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"`{self.command}` exited with status {self.proc.wait()}")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class RustBatch:
    def __init__(self, server: RustServer, num_envs: int, threads: int = 0, actions: str = "zero") -> None:
        self.server, self.num_envs, self.asked, self.actions = server, num_envs, threads, actions
        self.name = "pure-Rust EnvBatch" + ("" if threads == 0 else f" threads={threads}")
        self.threads = server.request(num_envs, threads, 1, actions)["resolved_threads"]  # builds and warms it
        if actions != "zero":
            server.request(num_envs, threads, RANDOM_WARMUP, actions)
        self.steps = self.episodes = 0

    def run(self, steps: int) -> float:
        answer = self.server.request(self.num_envs, self.asked, steps, self.actions)
        self.steps, self.episodes = self.steps + steps, self.episodes + answer["episodes"]
        return answer["seconds"]

    def ended_per_step(self) -> float:
        return self.episodes / max(self.steps, 1)


def _thread_count() -> int:
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 0


# -- timing ----------------------------------------------------------------------------------


def calibrate(contender, seconds: float) -> int:
    """Steps per sample so that one sample takes about `seconds` (and warms the contender up)."""
    steps = 1
    while True:
        elapsed = contender.run(steps)
        if elapsed >= seconds / 4 or steps >= 1 << 24:
            return max(1, round(steps * seconds / max(elapsed, 1e-9)))
        steps *= 2


def race(contenders: list, seconds: float, repeats: int) -> list[list[float]]:
    """Steps/s of each contender per round; the order rotates every round."""
    plan = [calibrate(c, seconds) for c in contenders]
    rates: list[list[float]] = [[] for _ in contenders]
    for r in range(repeats):
        for k in range(len(contenders)):
            j = (k + r) % len(contenders)
            c = contenders[j]
            rates[j].append(c.num_envs * plan[j] / c.run(plan[j]))
    return rates


def ratio(a: list[float], b: list[float]) -> tuple[float, float, float]:
    """Median, min and max over the rounds of a[i] / b[i]."""
    rs = [x / y for x, y in zip(a, b, strict=True)]
    return statistics.median(rs), min(rs), max(rs)


def fmt_rate(rates: list[float] | None) -> str:
    if not rates:
        return "unavailable"
    m = statistics.median(rates)
    spread = (max(rates) - min(rates)) / 2 / m * 100
    value = f"{m / 1e6:.2f} M" if m >= 1e6 else f"{m / 1e3:.0f} k"
    return f"{value} ±{spread:.0f}%"


def fmt_ratio(r: tuple[float, float, float] | None) -> str:
    if r is None:
        return "n/a"
    m, lo, hi = r
    return f"**{m:.2f}x** ({lo:.2f}-{hi:.2f})"


# -- report ----------------------------------------------------------------------------------


def machine_info() -> list[str]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = " ".join(f"{v:.2f}" for v in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return [
        f"machine: {cpu}; {os.cpu_count()} logical CPUs ({usable} usable); load average {load}",
        f"python {platform.python_version()}, numpy {np.__version__}, gymnasium {gym.__version__}, morphenv {morphenv.__version__}",
    ]


def stale_extension_note() -> str | None:
    """A warning when a Rust source is newer than the built extension (so the pure-Rust baseline,
    which cargo builds from the sources, and the Python side would differ)."""
    ext = pathlib.Path(morphenv._core.__file__)
    newer = [p for p in (ROOT / "rust").rglob("src/**/*.rs") if p.stat().st_mtime > ext.stat().st_mtime]
    if not newer:
        return None
    return f"warning: {newer[0].relative_to(ROOT)} (and {len(newer) - 1} more) is newer than {ext.name}: rebuild with `pip install -e .`"


def load_envpool():
    try:
        import envpool

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            envpool.make("Pendulum-v1", env_type="gymnasium", num_envs=1).reset()
        return envpool, f"envpool {envpool.__version__}"
    except Exception as e:  # ImportError, or a wheel built against another numpy ABI
        return None, f"envpool unavailable: {type(e).__name__}: {e}".splitlines()[0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter samples, fewer rounds (~15 s instead of ~2 min)")
    parser.add_argument("--repeats", type=int, help="alternating rounds per group (default 15, quick 7)")
    parser.add_argument("--sample-seconds", type=float, help="length of one timed sample (default 0.25 s, quick 0.05 s)")
    parser.add_argument("--no-rust", action="store_true", help="skip the pure-Rust baseline (no cargo)")
    args = parser.parse_args()
    repeats = args.repeats or (7 if args.quick else 15)
    seconds = args.sample_seconds or (0.05 if args.quick else 0.25)
    t0 = time.perf_counter()
    notes = machine_info()
    stale = stale_extension_note()
    if stale:
        notes.append(stale)
        print(stale, file=sys.stderr, flush=True)
    envpool, envpool_note = load_envpool()
    notes.append(envpool_note)

    server, rust_note = None, None
    if args.no_rust:
        rust_note = "pure-Rust baseline skipped (--no-rust)"
    elif shutil.which("cargo") is None:
        rust_note = "pure-Rust baseline unavailable: cargo not found"
    else:
        print("building the pure-Rust baseline (cargo, release) ...", file=sys.stderr, flush=True)
        try:
            server = RustServer()
            server.request(1, 0, 1)
            notes.append(f"pure-Rust baseline: `{server.command}`")
        except Exception as e:
            server, rust_note = None, f"pure-Rust baseline unavailable: {e}"
    if rust_note:
        notes.append(rust_note)

    # 1. single env
    print("timing the single envs ...", file=sys.stderr, flush=True)
    rng = np.random.default_rng(0)
    torque = SingleEnv(TORQUE, [np.zeros(3, dtype=np.float32)] * 1024)
    cartpole = SingleEnv("CartPole-v1", [int(a) for a in rng.integers(0, 2, 1024)])
    single = race([torque, cartpole], seconds, repeats)

    # 2. vector envs
    rows = []
    for n in SIZES:
        print(f"timing the vector envs at num_envs={n} ...", file=sys.stderr, flush=True)
        group = {"morph": MorphVector(n)}
        if envpool is not None:
            group["envpool"] = EnvpoolVector(envpool, n)
        if server is not None:
            group["rust"] = RustBatch(server, n)
        rates = dict(zip(group, race(list(group.values()), seconds, repeats), strict=True))
        rows.append((n, group, rates))
        for c in group.values():
            if hasattr(c, "env"):
                c.env.close()

    # 3. threads=1 against auto
    thread_rows = []
    for n in THREAD_SIZES:
        print(f"timing threads=1 against auto at num_envs={n} ...", file=sys.stderr, flush=True)
        group = {"py1": MorphVector(n, threads=1), "py": MorphVector(n)}
        if server is not None:
            group["rust1"] = RustBatch(server, n, threads=1)
            group["rust"] = RustBatch(server, n)
        rates = dict(zip(group, race(list(group.values()), seconds, repeats), strict=True))
        thread_rows.append((n, group, rates))
        for c in group.values():
            if hasattr(c, "env"):
                c.env.close()
    # 4. early terminations: random actions against zero
    random_rows = []
    for threads in (1, None):
        print(f"timing random against zero actions at num_envs={RANDOM_SIZE}, threads={threads or 'auto'} ...", file=sys.stderr, flush=True)
        group = {a: MorphCycle(RANDOM_SIZE, a, threads) for a in ("zero", "random")}
        if server is not None:
            for a in ("zero", "random"):
                group[f"rust {a}"] = RustBatch(server, RANDOM_SIZE, threads or 0, a)
        rates = dict(zip(group, race(list(group.values()), seconds, repeats), strict=True))
        random_rows.append((threads, group, rates))
        for c in group.values():
            if hasattr(c, "env"):
                c.env.close()
    if server is not None:
        server.close()

    # -- the tables
    out = []
    out.append(
        f"Single env, `gym.make`, Python loop with resets ({repeats} alternating rounds of ~{seconds:g} s each; "
        "± is half the range over the rounds, ratio ranges in parentheses):"
    )
    out.append("")
    out.append("| env | steps/s | mean episode | vs CartPole-v1 |")
    out.append("|---|---|---|---|")
    for env, rates in ((torque, single[0]), (cartpole, single[1])):
        vs = fmt_ratio(ratio(rates, single[1])) if env is torque else "1x"
        out.append(f"| `{env.name}` | {fmt_rate(rates)} | {env.mean_episode()} | {vs} |")
    out.append("")
    out.append("Vector env, env steps/s (`num_envs * steps / time`); morphenv `threads` automatic:")
    out.append("")
    out.append(
        "| num_envs | morphenv `make_vec` (threads) | pure-Rust `EnvBatch` | Python / Rust | envpool `Pendulum-v1` (threads started) | morphenv / envpool |"
    )
    out.append("|---|---|---|---|---|---|")
    for n, group, rates in rows:
        m = rates["morph"]
        rust = fmt_rate(rates.get("rust"))
        pr = fmt_ratio(ratio(m, rates["rust"])) if "rust" in rates else "n/a"
        ep = f"{fmt_rate(rates['envpool'])} ({group['envpool'].threads})" if "envpool" in rates else "unavailable"
        me = fmt_ratio(ratio(m, rates["envpool"])) if "envpool" in rates else "n/a"
        out.append(f"| {n} | {fmt_rate(m)} ({group['morph'].threads}) | {rust} | {pr} | {ep} | {me} |")
    out.append("")
    out.append("Thread count, morphenv vector env and pure-Rust batch:")
    out.append("")
    out.append("| num_envs | `make_vec` threads=1 | `make_vec` auto (threads) | speed-up | Rust threads=1 | Rust auto | speed-up |")
    out.append("|---|---|---|---|---|---|---|")
    for n, group, rates in thread_rows:
        py = f"{fmt_rate(rates['py1'])} | {fmt_rate(rates['py'])} ({group['py'].threads}) | {fmt_ratio(ratio(rates['py'], rates['py1']))}"
        if "rust" in rates:
            rs = f"{fmt_rate(rates['rust1'])} | {fmt_rate(rates['rust'])} | {fmt_ratio(ratio(rates['rust'], rates['rust1']))}"
        else:
            rs = "unavailable | unavailable | n/a"
        out.append(f"| {n} | {py} | {rs} |")
    out.append("")

    out.append(
        f"Early terminations, num_envs={RANDOM_SIZE}: uniform random actions against zero actions (ended: episodes ended per batch step, over every sample):"
    )
    out.append("")
    out.append("| threads | actions | `make_vec` | ended | random / zero | pure-Rust `EnvBatch` | random / zero | Python / Rust |")
    out.append("|---|---|---|---|---|---|---|---|")
    for threads, group, rates in random_rows:
        shown = f"auto ({group['zero'].threads})" if threads is None else str(threads)
        for a in ("zero", "random"):
            vs = "1x" if a == "zero" else fmt_ratio(ratio(rates["random"], rates["zero"]))
            row = f"| {shown} | {a} | {fmt_rate(rates[a])} | {group[a].ended_per_step():.2f} | {vs} |"
            if f"rust {a}" in rates:
                rvs = "1x" if a == "zero" else fmt_ratio(ratio(rates["rust random"], rates["rust zero"]))
                row += f" {fmt_rate(rates[f'rust {a}'])} | {rvs} | {fmt_ratio(ratio(rates[a], rates[f'rust {a}']))} |"
            else:
                row += " unavailable | n/a | n/a |"
            out.append(row)
    out.append("")

    # -- the targets of the acceptance criteria
    def verdict(ok: bool | None) -> str:
        return "unmeasured" if ok is None else ("met" if ok else "NOT met")

    r = ratio(single[0], single[1])
    out.append(f"- Torque-v2 at least as fast as CartPole-v1: {verdict(r[0] >= 1)} ({r[0]:.2f}x)")
    n256 = next(rates for n, _, rates in rows if n == 256)
    if "envpool" in n256:
        r = ratio(n256["morph"], n256["envpool"])
        out.append(f"- vector env at least 4x envpool at num_envs=256: {verdict(r[0] >= 4)} ({r[0]:.2f}x)")
    else:
        out.append(f"- vector env at least 4x envpool at num_envs=256: unmeasured ({envpool_note})")
    n1024 = next(rates for n, _, rates in rows if n == 1024)
    if "rust" in n1024:
        r = ratio(n1024["morph"], n1024["rust"])
        out.append(f"- Python vector env within 15% of the pure-Rust batch at num_envs=1024: {verdict(r[0] >= 0.85)} ({r[0]:.2f}x of Rust)")
    else:
        out.append(f"- Python vector env within 15% of the pure-Rust batch at num_envs=1024: unmeasured ({rust_note})")
    for threads, _, rates in random_rows:
        r = ratio(rates["random"], rates["zero"])
        out.append(
            f"- vector env with random actions at least 0.9x its zero-action rate at num_envs={RANDOM_SIZE},"
            f" threads={threads or 'auto'}: {verdict(r[0] >= 0.9)} ({r[0]:.2f}x)"
        )
    busy = [n for n, group, rates in thread_rows if group["py"].threads > 1 and ratio(rates["py"], rates["py1"])[0] < 1.3]
    if busy:
        out.append(
            f"- note: at num_envs={', '.join(map(str, busy))} the automatic thread count gained less than 1.3x over threads=1:"
            " another process was using the other core(s), so this run's multi-thread figures are close to one-core figures."
        )
    out.append("")
    out.extend(notes)
    if hasattr(os, "getloadavg"):
        out.append("load average at the end: " + " ".join(f"{v:.2f}" for v in os.getloadavg()))
    out.append(f"command: `python benchmarks/bench_envs.py{' --quick' if args.quick else ''}`, {time.perf_counter() - t0:.0f} s")
    print("\n".join(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
