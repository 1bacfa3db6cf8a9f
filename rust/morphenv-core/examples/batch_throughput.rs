//! Throughput of the pure-Rust batch step ([`EnvBatch::step`]), no Python: the baseline that
//! `benchmarks/bench_envs.py` holds the Python vector env against.
//!
//! The batch is the one `gym.make_vec("morphenv/Torque-v2", num_envs=N,
//! vectorization_mode="vector_entry_point")` builds: default [`EnvConfig`] (Torque kind, random
//! scenario, rudder MFAC actuation, 3600-step episodes), NextStep autoreset, reset with seed 0,
//! then stepped with a preallocated all-zero action, so it runs through episode ends and
//! autoresets exactly like the Python side. `--kind gain_tuning` (or `residual`) builds that
//! kind instead, otherwise the same (a GainTuning step runs its 10 control steps). `--actions
//! random` steps it instead with [`RANDOM_ACTION_ROWS`] preallocated batches of actions uniform on
//! `[-1, 1)` (seeded, so every run draws the same), taken in turn: such episodes mostly end early,
//! by a divergence, so the batch spends part of its time in autoresets. `--observation adaptive`
//! and `--history K` set those fields of the config (what the v3 envs observe).
//!
//! Two ways to run it:
//!
//! ```text
//! cargo run --release -p morphenv-core --example batch_throughput -- [N ...] [--threads T] [--seconds S] [--kind K] [--actions A]
//! cargo run --release -p morphenv-core --example batch_throughput -- --serve [--kind K]
//! ```
//!
//! The first times each `N` (default 1 16 256 1024) for about `S` seconds (default 1), or for
//! exactly `K` batch steps with `--steps K` (for instruction counts under callgrind), and prints
//! one JSON object per line; `--threads 1` against the default 0 shows what the thread pool gains. With `--serve` it reads requests `N THREADS STEPS [ACTIONS]` from stdin, one
//! a line (`ACTIONS` is `zero`, the default, or `random`), and answers each with one JSON line,
//! keeping one batch per `(N, THREADS, ACTIONS)` alive between requests; the Python benchmark drives it this way so it can alternate the Rust and Python
//! contenders within one run. `THREADS` 0 is the automatic choice, as in Python.
//!
//! Each answer: `{"kind", "actions", "num_envs", "threads" (as asked), "resolved_threads", "steps",
//! "seconds", "steps_per_s", "episodes"}` (`episodes`: episodes that ended during the timed steps) with `steps_per_s = num_envs * steps / seconds` (env steps).

use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::time::Instant;

use morphenv_core::batch::{AutoReset, EnvBatch};
use morphenv_core::env::{EnvConfig, EnvKind, ObservationKind};
use morphenv_core::rng::StableRng;
use morphenv_core::schema::Named;

/// Batches of random actions `--actions random` cycles through: enough that no sub-env sees a
/// short cycle within an episode that matters, few enough to stay in cache.
const RANDOM_ACTION_ROWS: usize = 64;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Actions {
    Zero,
    Random,
}

impl Actions {
    fn by_name(name: &str) -> Option<Self> {
        match name {
            "zero" => Some(Actions::Zero),
            "random" => Some(Actions::Random),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Actions::Zero => "zero",
            Actions::Random => "random",
        }
    }
}

struct Bench {
    batch: EnvBatch,
    /// One or [`RANDOM_ACTION_ROWS`] batches of actions, `num_envs * act_dim` each, taken in turn.
    actions: Vec<Vec<f64>>,
    which: Actions,
    next: usize,
    threads: usize,
    episodes: u64,
}

impl Bench {
    fn new(config: &EnvConfig, num_envs: usize, threads: usize, which: Actions) -> Self {
        let mut batch = EnvBatch::new(config.clone(), num_envs, AutoReset::NextStep).unwrap_or_else(|e| fail(&e.to_string()));
        batch.reset(Some(0), threads);
        let len = num_envs * batch.act_dim();
        let actions = match which {
            Actions::Zero => vec![vec![0.0; len]],
            Actions::Random => {
                let mut rng = StableRng::seed_from_u64(0);
                (0..RANDOM_ACTION_ROWS)
                    .map(|_| (0..len).map(|_| rng.uniform_in(-1.0, 1.0)).collect())
                    .collect()
            }
        };
        Bench {
            batch,
            actions,
            which,
            next: 0,
            threads,
            episodes: 0,
        }
    }

    /// Times `steps` batch steps, in seconds; counts the episodes that ended.
    fn run(&mut self, steps: usize) -> f64 {
        let mut ended = 0u64;
        let start = Instant::now();
        for _ in 0..steps {
            let actions = &self.actions[self.next];
            self.next = (self.next + 1) % self.actions.len();
            self.batch.step(actions, self.threads).expect("valid actions");
            std::hint::black_box(self.batch.observations());
            let (te, tr) = (self.batch.terminated(), self.batch.truncated());
            ended += te.iter().zip(tr).filter(|&(&a, &b)| a | b).count() as u64;
        }
        let seconds = start.elapsed().as_secs_f64();
        self.episodes = ended;
        seconds
    }

    fn report(&self, steps: usize, seconds: f64) -> String {
        let n = self.batch.len();
        format!(
            "{{\"kind\": \"{}\", \"actions\": \"{}\", \"num_envs\": {n}, \"threads\": {}, \"resolved_threads\": {}, \"steps\": {steps}, \"seconds\": {seconds:.9}, \"steps_per_s\": {:.1}, \"episodes\": {}}}",
            self.batch.config().kind.name(),
            self.which.name(),
            self.threads,
            self.batch.resolve_threads(self.threads),
            (n * steps) as f64 / seconds,
            self.episodes
        )
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("batch_throughput: {msg}");
    std::process::exit(2);
}

fn parse<T: std::str::FromStr>(what: &str, s: Option<String>) -> T {
    let s = s.unwrap_or_else(|| fail(&format!("{what} needs a value")));
    s.parse().unwrap_or_else(|_| fail(&format!("bad {what}: {s:?}")))
}

fn serve(config: &EnvConfig) {
    let mut benches: HashMap<(usize, usize, Actions), Bench> = HashMap::new();
    let stdout = std::io::stdout();
    for line in std::io::stdin().lock().lines() {
        let line = line.unwrap_or_else(|e| fail(&format!("reading stdin: {e}")));
        let bad = || -> ! { fail(&format!("bad request {line:?}: want `N THREADS STEPS [zero|random]`")) };
        let fields: Vec<&str> = line.split_whitespace().collect();
        if fields.is_empty() {
            continue;
        }
        let (n, threads, steps, which) = match fields[..] {
            [n, t, s] | [n, t, s, _] => (
                n.parse::<usize>().unwrap_or_else(|_| bad()),
                t.parse::<usize>().unwrap_or_else(|_| bad()),
                s.parse::<usize>().unwrap_or_else(|_| bad()),
                fields
                    .get(3)
                    .map_or(Some(Actions::Zero), |a| Actions::by_name(a))
                    .unwrap_or_else(|| bad()),
            ),
            _ => bad(),
        };
        if n == 0 || steps == 0 {
            fail(&format!("bad request {line:?}: N and STEPS must be >= 1"));
        }
        let bench = benches.entry((n, threads, which)).or_insert_with(|| {
            let mut b = Bench::new(config, n, threads, which);
            b.run(3); // first steps start the thread pool and warm the caches
            b
        });
        let seconds = bench.run(steps);
        let mut out = stdout.lock();
        writeln!(out, "{}", bench.report(steps, seconds))
            .and_then(|_| out.flush())
            .unwrap_or_else(|e| fail(&format!("writing stdout: {e}")));
    }
}

fn main() {
    let mut sizes = Vec::new();
    let mut threads = 0usize;
    let mut seconds = 1.0f64;
    let mut kind = EnvKind::Torque;
    let mut which = Actions::Zero;
    let mut fixed_steps: Option<usize> = None;
    let mut serving = false;
    let mut observation = ObservationKind::Blind;
    let mut history = 1usize;
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        match arg.as_str() {
            "--serve" => serving = true,
            "--threads" => threads = parse("--threads", args.next()),
            "--seconds" => seconds = parse("--seconds", args.next()),
            "--kind" => {
                let name: String = parse("--kind", args.next());
                kind = EnvKind::by_name(&name).unwrap_or_else(|e| fail(&e.to_string()));
            }
            "--steps" => fixed_steps = Some(parse("--steps", args.next())),
            "--observation" => {
                let name: String = parse("--observation", args.next());
                observation = ObservationKind::by_name(&name).unwrap_or_else(|e| fail(&e.to_string()));
            }
            "--history" => history = parse("--history", args.next()),
            "--actions" => {
                let name: String = parse("--actions", args.next());
                which = Actions::by_name(&name).unwrap_or_else(|| fail(&format!("bad --actions: {name:?} (zero or random)")));
            }
            "-h" | "--help" => {
                println!(
                    "usage: batch_throughput [N ...] [--threads T] [--seconds S] [--kind K] [--actions zero|random] [--steps K] [--observation O] [--history K] | --serve [--kind K]"
                );
                return;
            }
            other => sizes.push(parse::<usize>("N", Some(other.to_string()))),
        }
    }
    let config = EnvConfig {
        kind,
        observation,
        history,
        ..EnvConfig::default()
    };
    if serving {
        return serve(&config);
    }
    if sizes.is_empty() {
        sizes = vec![1, 16, 256, 1024];
    }
    for n in sizes {
        if n == 0 {
            fail("N must be >= 1");
        }
        let mut bench = Bench::new(&config, n, threads, which);
        if let Some(steps) = fixed_steps {
            let elapsed = bench.run(steps);
            println!("{}", bench.report(steps, elapsed));
            continue;
        }
        // Calibrate on ~0.1 s, then time about `seconds`.
        let mut steps = 1;
        while bench.run(steps) < 0.1 / 8.0 {
            steps *= 2;
        }
        let per_step = bench.run(steps) / steps as f64;
        let steps = ((seconds / per_step) as usize).max(1);
        let elapsed = bench.run(steps);
        println!("{}", bench.report(steps, elapsed));
    }
}
