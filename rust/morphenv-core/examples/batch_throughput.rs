//! Throughput of the pure-Rust batch step ([`EnvBatch::step`]), no Python: the baseline that
//! `benchmarks/bench_envs.py` holds the Python vector env against.
//!
//! The batch is the one `gym.make_vec("morphenv/Torque-v2", num_envs=N,
//! vectorization_mode="vector_entry_point")` builds: default [`EnvConfig`] (Torque kind, random
//! scenario, rudder MFAC actuation, 3600-step episodes), NextStep autoreset, reset with seed 0,
//! then stepped with a preallocated all-zero action, so it runs through episode ends and
//! autoresets exactly like the Python side. `--kind gain_tuning` (or `residual`) builds that
//! kind instead, otherwise the same (a GainTuning step runs its 10 control steps).
//!
//! Two ways to run it:
//!
//! ```text
//! cargo run --release -p morphenv-core --example batch_throughput -- [N ...] [--threads T] [--seconds S] [--kind K]
//! cargo run --release -p morphenv-core --example batch_throughput -- --serve [--kind K]
//! ```
//!
//! The first times each `N` (default 1 16 256 1024) for about `S` seconds (default 1) and prints
//! one JSON object per line; `--threads 1` against the default 0 shows what the thread pool gains. With `--serve` it reads requests `N THREADS STEPS` from stdin, one a
//! line, and answers each with one JSON line, keeping one batch per `(N, THREADS)` alive between
//! requests; the Python benchmark drives it this way so it can alternate the Rust and Python
//! contenders within one run. `THREADS` 0 is the automatic choice, as in Python.
//!
//! Each answer: `{"kind", "num_envs", "threads" (as asked), "resolved_threads", "steps", "seconds",
//! "steps_per_s"}` with `steps_per_s = num_envs * steps / seconds` (env steps).

use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::time::Instant;

use morphenv_core::batch::{AutoReset, EnvBatch};
use morphenv_core::env::{EnvConfig, EnvKind};

struct Bench {
    batch: EnvBatch,
    actions: Vec<f64>,
    threads: usize,
}

impl Bench {
    fn new(kind: EnvKind, num_envs: usize, threads: usize) -> Self {
        let config = EnvConfig {
            kind,
            ..EnvConfig::default()
        };
        let mut batch = EnvBatch::new(config, num_envs, AutoReset::NextStep).expect("default config is valid");
        batch.reset(Some(0), threads);
        let actions = vec![0.0; num_envs * batch.act_dim()];
        Bench { batch, actions, threads }
    }

    /// Times `steps` batch steps, in seconds.
    fn run(&mut self, steps: usize) -> f64 {
        let start = Instant::now();
        for _ in 0..steps {
            self.batch.step(&self.actions, self.threads).expect("valid actions");
            std::hint::black_box(self.batch.observations());
        }
        start.elapsed().as_secs_f64()
    }

    fn report(&self, steps: usize, seconds: f64) -> String {
        let n = self.batch.len();
        format!(
            "{{\"kind\": \"{}\", \"num_envs\": {n}, \"threads\": {}, \"resolved_threads\": {}, \"steps\": {steps}, \"seconds\": {seconds:.9}, \"steps_per_s\": {:.1}}}",
            self.batch.config().kind.name(),
            self.threads,
            self.batch.resolve_threads(self.threads),
            (n * steps) as f64 / seconds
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

fn serve(kind: EnvKind) {
    let mut benches: HashMap<(usize, usize), Bench> = HashMap::new();
    let stdout = std::io::stdout();
    for line in std::io::stdin().lock().lines() {
        let line = line.unwrap_or_else(|e| fail(&format!("reading stdin: {e}")));
        let fields: Vec<usize> = line
            .split_whitespace()
            .map(|f| {
                f.parse()
                    .unwrap_or_else(|_| fail(&format!("bad request {line:?}: want `N THREADS STEPS`")))
            })
            .collect();
        let [n, threads, steps] = fields[..] else {
            if fields.is_empty() {
                continue;
            }
            fail(&format!("bad request {line:?}: want `N THREADS STEPS`"));
        };
        if n == 0 || steps == 0 {
            fail(&format!("bad request {line:?}: N and STEPS must be >= 1"));
        }
        let bench = benches.entry((n, threads)).or_insert_with(|| {
            let mut b = Bench::new(kind, n, threads);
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
    let mut serving = false;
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
            "-h" | "--help" => {
                println!("usage: batch_throughput [N ...] [--threads T] [--seconds S] [--kind K] | --serve [--kind K]");
                return;
            }
            other => sizes.push(parse::<usize>("N", Some(other.to_string()))),
        }
    }
    if serving {
        return serve(kind);
    }
    if sizes.is_empty() {
        sizes = vec![1, 16, 256, 1024];
    }
    for n in sizes {
        if n == 0 {
            fail("N must be >= 1");
        }
        let mut bench = Bench::new(kind, n, threads);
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
