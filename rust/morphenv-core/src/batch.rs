//! [`EnvBatch`]: `N` environments in one object, stepped together (the Rust side of the vector
//! env), with preallocated output buffers and Gymnasium's two autoreset modes.
//!
//! - Seeding, envpool style: `reset(Some(s))` resets sub-env `i` with seed `s + i` (wrapping), and
//!   a batch fresh from [`EnvBatch::new`] has sub-env `i`'s episode stream seeded `i`. Autoresets
//!   call `reset(None)` on the sub-env, so sub-env `i` follows exactly the trajectory of a single
//!   [`Env`] reset with seed `s + i` and then reset with `None` at the end of each episode.
//! - The whole action array is checked (length `N * act_dim`, every value finite) before any env
//!   moves: a refused step changes nothing.
//! - Threads: the envs are split into contiguous chunks, one per thread; every env writes only its
//!   own rows of the buffers, so the results are bit-identical whatever the thread count. The
//!   threads are a small persistent pool started on first use: spawning threads per step costs
//!   about 90 us on the 2-core development VM, a condition-variable wake-up 10 to 20 us. Workers
//!   poll for up to 50 us after a job only while jobs arrive back to back, and otherwise block,
//!   so a batch driven from Python with a policy between steps costs no idle CPU. The calling
//!   thread runs one chunk itself. A process forked from one with a running pool (e.g. by
//!   `multiprocessing`) starts its own workers. `threads = 0` picks automatically
//!   ([`EnvBatch::auto_threads`]); an explicit count is used as given (at most one per env).
//!
//! Buffers (row `i` is sub-env `i`), valid after each `reset` and `step`:
//! `observations` (`N x obs_dim` f32, [`EnvBatch::obs_dim`]), `rewards` (f64), `terminated`, `truncated`, `terminations`
//! (the divergence reason, [`Termination::None`] unless terminated this step), `was_reset`
//! (NextStep only: the sub-envs this step reset instead of stepping), and, for the episodes that
//! ended, `final_observations` / `has_final` (SameStep only) and `episode_indices` /
//! `episode_returns` / `episode_lengths` (both modes).

use std::sync::Mutex;

use crate::env::{Env, EnvConfig};
use crate::error::{Error, Result};
use crate::indices::Indices;
use crate::pool::{Pool, lock};
use crate::scenario::{Termination, attitude_error};

// Defined here until they moved next to `Termination`; re-exported for existing callers.
pub use crate::scenario::{TERMINATIONS, termination_code};

/// Below this many control steps of work per thread, an extra thread costs more than it saves
/// (measured: a pool wake-up costs as much as 15 to 20 control steps of about 1 us).
pub const MIN_STEPS_PER_THREAD: usize = 32;

/// What happens when a sub-env's episode ends (Gymnasium 1.x `AutoresetMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AutoReset {
    /// Gymnasium's default: the step after the one that ended the episode resets the sub-env; its
    /// action is ignored, its reward is 0, its flags are false and its observation is the first of
    /// the new episode.
    NextStep,
    /// The step that ends the episode also resets the sub-env: its observation is the first of the
    /// new episode, the last one of the ended episode is in `final_observations` (with `has_final`).
    SameStep,
}

impl AutoReset {
    /// The spellings [`AutoReset::by_name`] accepts (Gymnasium's `AutoresetMode.NEXT_STEP` and `SAME_STEP`).
    pub const NAMES: [&'static str; 2] = ["next_step", "same_step"];

    /// The mode named `next_step` or `same_step`; any other name is refused, listing those.
    pub fn by_name(name: &str) -> Result<Self> {
        match name {
            "next_step" => Ok(AutoReset::NextStep),
            "same_step" => Ok(AutoReset::SameStep),
            other => Err(Error::unknown("autoreset", other, &Self::NAMES)),
        }
    }

    /// The mode's name, as [`AutoReset::by_name`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            AutoReset::NextStep => "next_step",
            AutoReset::SameStep => "same_step",
        }
    }
}

/// Most sub-envs of a batch: 65 536. A sub-env takes about 7 kB with the default random
/// scenarios (460 MB at the bound) and up to about 60 kB with the most noise tones; the
/// buffers add under 200 bytes each. Checked before anything is allocated.
pub const MAX_NUM_ENVS: usize = 65_536;

/// `N` environments; see the module docs.
pub struct EnvBatch {
    envs: Vec<Env>,
    mode: AutoReset,
    act_dim: usize,
    /// Observation values per sub-env (the same for all: one config).
    obs_dim: usize,
    /// Control steps one env step runs (the decision interval for GainTuning, else 1).
    steps_per_action: usize,
    started: bool,
    /// NextStep: the sub-env ended at the previous step and is reset by the next.
    pending: Vec<bool>,
    /// NextStep: the sub-env was reset by the last step (it was pending).
    was_reset: Vec<bool>,
    obs: Vec<f32>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    terminations: Vec<Termination>,
    has_final: Vec<bool>,
    final_obs: Vec<f32>,
    /// `(ase, atae, tec)` per env of its last finished episode; NaN before the first.
    final_indices: Vec<f64>,
    final_returns: Vec<f64>,
    final_lengths: Vec<u64>,
    cores: usize,
    pool: Option<Pool>,
}

/// One chunk's rows of every buffer.
struct Chunk<'a> {
    envs: &'a mut [Env],
    pending: &'a mut [bool],
    was_reset: &'a mut [bool],
    obs: &'a mut [f32],
    rewards: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    terminations: &'a mut [Termination],
    has_final: &'a mut [bool],
    final_obs: &'a mut [f32],
    final_indices: &'a mut [f64],
    final_returns: &'a mut [f64],
    final_lengths: &'a mut [u64],
}

/// The first `n` items of `s`, leaving the rest in `s`.
fn take<'a, T>(s: &mut &'a mut [T], n: usize) -> &'a mut [T] {
    let (head, tail) = std::mem::take(s).split_at_mut(n);
    *s = tail;
    head
}

impl EnvBatch {
    /// `num_envs` (in `[1, MAX_NUM_ENVS]`) environments of `config`, sub-env `i`'s episode
    /// stream seeded `i`. Call [`EnvBatch::reset`] before stepping.
    pub fn new(config: EnvConfig, num_envs: usize, mode: AutoReset) -> Result<Self> {
        if !(1..=MAX_NUM_ENVS).contains(&num_envs) {
            return Err(Error::invalid("num_envs", num_envs, format!("[1, {MAX_NUM_ENVS}]")));
        }
        // The config's own checks (the history's bound among them) before any sub-env exists.
        config.validate()?;
        let envs = (0..num_envs)
            .map(|i| Env::with_stream_seed(config.clone(), i as u64))
            .collect::<Result<Vec<_>>>()?;
        let act_dim = config.kind.act_dim();
        let obs_dim = envs[0].obs_dim();
        let steps_per_action = if config.kind == crate::env::EnvKind::GainTuning {
            config.decision_interval
        } else {
            1
        };
        let mut batch = EnvBatch {
            envs,
            mode,
            act_dim,
            obs_dim,
            steps_per_action,
            started: false,
            pending: vec![false; num_envs],
            was_reset: vec![false; num_envs],
            obs: vec![0.0; num_envs * obs_dim],
            rewards: vec![0.0; num_envs],
            terminated: vec![false; num_envs],
            truncated: vec![false; num_envs],
            terminations: vec![Termination::None; num_envs],
            has_final: vec![false; num_envs],
            final_obs: vec![0.0; num_envs * obs_dim],
            final_indices: vec![f64::NAN; num_envs * 3],
            final_returns: vec![f64::NAN; num_envs],
            final_lengths: vec![0; num_envs],
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            pool: None,
        };
        for (env, obs) in batch.envs.iter().zip(batch.obs.chunks_exact_mut(obs_dim)) {
            env.observe(obs);
        }
        Ok(batch)
    }

    /// Number of sub-envs, in `[1, MAX_NUM_ENVS]`.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false (a batch has at least one sub-env); beside [`EnvBatch::len`] for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Action values per sub-env (the same for all: one config).
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }

    /// Observation values per sub-env ([`Env::obs_dim`]).
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// When a sub-env whose episode ended is reset.
    pub fn autoreset(&self) -> AutoReset {
        self.mode
    }

    /// The config every sub-env was built from.
    pub fn config(&self) -> &EnvConfig {
        self.envs[0].config()
    }

    /// Sub-env `i`.
    pub fn env(&self, i: usize) -> &Env {
        &self.envs[i]
    }

    /// The thread count `threads = 0` resolves to: one thread per `MIN_STEPS_PER_THREAD` control
    /// steps of work per batch step, at most the number of cores.
    pub fn auto_threads(&self) -> usize {
        (self.envs.len() * self.steps_per_action / MIN_STEPS_PER_THREAD).clamp(1, self.cores)
    }

    /// The threads a call with `threads` uses: `0` is [`EnvBatch::auto_threads`]; never more than
    /// the envs.
    pub fn resolve_threads(&self, threads: usize) -> usize {
        let t = if threads == 0 { self.auto_threads() } else { threads };
        t.clamp(1, self.envs.len())
    }

    /// Resets every sub-env: with `Some(s)`, sub-env `i` with seed `s + i` (wrapping); with
    /// `None`, each continues its own episode stream. Clears the flags and rewards.
    ///
    /// # Panics
    /// Only on a bug in the core, where [`EnvBatch::reset_each`] and [`EnvBatch::step`] return
    /// [`Error::Internal`]; the Python binding reports the panic as `InternalError`.
    pub fn reset(&mut self, seed: Option<u64>, threads: usize) {
        // A reset refuses nothing: its only error is the internal one.
        if let Err(Error::Internal { message }) = self.reset_by(&|i| seed.map(|s| s.wrapping_add(i as u64)), threads) {
            panic!("{message}");
        }
    }

    /// Resets sub-env `i` with `seeds[i]`. Refused, with nothing changed, unless there is one
    /// seed per sub-env.
    pub fn reset_each(&mut self, seeds: &[u64], threads: usize) -> Result<()> {
        if seeds.len() != self.envs.len() {
            return Err(Error::invalid_value(
                "seeds",
                format!("needs one seed per sub-env ({}), got {}", self.envs.len(), seeds.len()),
            ));
        }
        self.reset_by(&|i| Some(seeds[i]), threads)
    }

    fn reset_by(&mut self, seed_of: &(dyn Fn(usize) -> Option<u64> + Sync), threads: usize) -> Result<()> {
        let threads = self.resolve_threads(threads);
        let od = self.obs_dim;
        self.run_chunks(threads, |offset, c| {
            for (j, env) in c.envs.iter_mut().enumerate() {
                env.start(seed_of(offset + j));
                env.observe(&mut c.obs[j * od..(j + 1) * od]);
            }
            c.pending.fill(false);
            c.was_reset.fill(false);
            c.rewards.fill(0.0);
            c.terminated.fill(false);
            c.truncated.fill(false);
            c.terminations.fill(Termination::None);
            c.has_final.fill(false);
        })?;
        self.started = true;
        Ok(())
    }

    /// Steps every sub-env with its row of `actions` (`N x act_dim`, row-major) and fills the
    /// buffers. Refused, with nothing changed, before the first reset or when `actions` has the
    /// wrong length or a non-finite value (anywhere, even in a row NextStep would ignore). An
    /// [`Error::Internal`] (a bug) leaves the sub-envs part-stepped: the batch then refuses to
    /// step until it is reset.
    pub fn step(&mut self, actions: &[f64], threads: usize) -> Result<()> {
        if !self.started {
            return Err(Error::invalid_value("step", "the batch has not been reset: call reset first"));
        }
        let (n, d) = (self.envs.len(), self.act_dim);
        if actions.len() != n * d {
            return Err(Error::invalid_value(
                "actions",
                format!("must hold num_envs x act_dim = {n} x {d} = {} values, got {}", n * d, actions.len()),
            ));
        }
        if let Some(i) = actions.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                name: format!("actions[{}][{}]", i / d, i % d),
                value: actions[i],
            });
        }
        let mode = self.mode;
        let od = self.obs_dim;
        let threads = self.resolve_threads(threads);
        self.run_chunks(threads, |offset, c| {
            for j in 0..c.envs.len() {
                let env = &mut c.envs[j];
                let obs = &mut c.obs[j * od..(j + 1) * od];
                c.has_final[j] = false;
                c.terminations[j] = Termination::None;
                c.was_reset[j] = c.pending[j];
                if c.pending[j] {
                    c.pending[j] = false;
                    env.start(None);
                    env.observe(obs);
                    c.rewards[j] = 0.0;
                    c.terminated[j] = false;
                    c.truncated[j] = false;
                    continue;
                }
                let i = offset + j;
                let r = env
                    .step(&actions[i * d..(i + 1) * d])
                    .expect("actions checked and every env running");
                c.rewards[j] = r.reward;
                c.terminated[j] = r.terminated;
                c.truncated[j] = r.truncated;
                c.terminations[j] = r.termination;
                if r.terminated || r.truncated {
                    let idx = env.indices();
                    c.final_indices[3 * j..3 * j + 3].copy_from_slice(&[idx.ase, idx.atae, idx.tec]);
                    c.final_returns[j] = env.episode_return();
                    c.final_lengths[j] = env.step_index() as u64;
                    match mode {
                        AutoReset::NextStep => {
                            env.observe(obs);
                            c.pending[j] = true;
                        }
                        AutoReset::SameStep => {
                            env.observe(&mut c.final_obs[j * od..(j + 1) * od]);
                            c.has_final[j] = true;
                            env.start(None);
                            env.observe(obs);
                        }
                    }
                } else {
                    env.observe(obs);
                }
            }
        })
    }

    /// Splits the envs and buffers into `threads` contiguous chunks and runs `f(first env index,
    /// chunk)` on each, the last chunk on the calling thread. A panic in any chunk is a bug that
    /// left some envs half-updated: it comes back as [`Error::Internal`] and un-starts the batch,
    /// so that nothing steps again before a reset.
    fn run_chunks(&mut self, threads: usize, f: impl Fn(usize, Chunk<'_>) + Sync) -> Result<()> {
        let result = self.run_chunks_unguarded(threads, f);
        result.map_err(|payload| {
            self.started = false;
            Error::from_panic(&*payload)
        })
    }

    fn run_chunks_unguarded(&mut self, threads: usize, f: impl Fn(usize, Chunk<'_>) + Sync) -> std::thread::Result<()> {
        let n = self.envs.len();
        let od = self.obs_dim;
        let size = n.div_ceil(threads.max(1));
        let mut envs = &mut self.envs[..];
        let mut pending = &mut self.pending[..];
        let mut was_reset = &mut self.was_reset[..];
        let mut obs = &mut self.obs[..];
        let mut rewards = &mut self.rewards[..];
        let mut terminated = &mut self.terminated[..];
        let mut truncated = &mut self.truncated[..];
        let mut terminations = &mut self.terminations[..];
        let mut has_final = &mut self.has_final[..];
        let mut final_obs = &mut self.final_obs[..];
        let mut final_indices = &mut self.final_indices[..];
        let mut final_returns = &mut self.final_returns[..];
        let mut final_lengths = &mut self.final_lengths[..];
        let mut chunks = Vec::with_capacity(threads);
        let mut offset = 0;
        while offset < n {
            let m = size.min(n - offset);
            let chunk = Chunk {
                envs: take(&mut envs, m),
                pending: take(&mut pending, m),
                was_reset: take(&mut was_reset, m),
                obs: take(&mut obs, m * od),
                rewards: take(&mut rewards, m),
                terminated: take(&mut terminated, m),
                truncated: take(&mut truncated, m),
                terminations: take(&mut terminations, m),
                has_final: take(&mut has_final, m),
                final_obs: take(&mut final_obs, m * od),
                final_indices: take(&mut final_indices, 3 * m),
                final_returns: take(&mut final_returns, m),
                final_lengths: take(&mut final_lengths, m),
            };
            chunks.push((offset, chunk));
            offset += m;
        }
        if chunks.len() == 1 {
            let (offset, chunk) = chunks.pop().expect("one chunk");
            return std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(offset, chunk)));
        }
        let workers = chunks.len() - 1;
        let slots: Vec<Mutex<Option<(usize, Chunk<'_>)>>> = chunks.into_iter().map(|c| Mutex::new(Some(c))).collect();
        let job = |i: usize| {
            let (offset, chunk) = lock(&slots[i]).take().expect("each chunk runs once");
            f(offset, chunk);
        };
        if self.pool.as_ref().is_some_and(|p| p.pid != std::process::id()) {
            // This process was forked from the one that started the workers (e.g. by
            // multiprocessing): they exist only there, so start new ones here.
            self.pool = None;
        }
        let pool = self.pool.get_or_insert_with(Pool::new);
        pool.ensure(workers);
        pool.run(workers, &job)
    }

    /// `N x obs_dim` observations, row-major.
    pub fn observations(&self) -> &[f32] {
        &self.obs
    }

    /// Each sub-env's reward for the last step (0 for one that was only reset, under [`AutoReset::NextStep`]).
    pub fn rewards(&self) -> &[f64] {
        &self.rewards
    }

    /// Per sub-env: the last step ended its episode by a divergence.
    pub fn terminated(&self) -> &[bool] {
        &self.terminated
    }

    /// Per sub-env: the last step ended its episode at its length or time limit.
    pub fn truncated(&self) -> &[bool] {
        &self.truncated
    }

    /// NextStep: which sub-envs the last step reset instead of stepping (their episode ended at
    /// the step before), so that their row holds the first observation of the new episode and a
    /// reward of 0. Always false under SameStep and after [`EnvBatch::reset`].
    pub fn was_reset(&self) -> &[bool] {
        &self.was_reset
    }

    /// Why each sub-env terminated this step ([`Termination::None`] unless it did).
    pub fn terminations(&self) -> &[Termination] {
        &self.terminations
    }

    /// SameStep: which sub-envs ended this step, so that their row of `final_observations` holds
    /// the last observation of the ended episode. Always false under NextStep.
    pub fn has_final(&self) -> &[bool] {
        &self.has_final
    }

    /// `N x obs_dim`; row `i` is meaningful only where `has_final[i]`.
    pub fn final_observations(&self) -> &[f32] {
        &self.final_obs
    }

    /// `N x 3` `(ase, atae, tec)` of each sub-env's last finished episode (NaN before the first).
    pub fn episode_indices(&self) -> &[f64] {
        &self.final_indices
    }

    /// The last finished episode's indices of sub-env `i`, if one finished.
    pub fn last_indices(&self, i: usize) -> Option<Indices> {
        let v = &self.final_indices[3 * i..3 * i + 3];
        (!v[0].is_nan()).then(|| Indices {
            ase: v[0],
            atae: v[1],
            tec: v[2],
        })
    }

    /// Return of each sub-env's last finished episode (NaN before the first).
    pub fn episode_returns(&self) -> &[f64] {
        &self.final_returns
    }

    /// Length in control steps of each sub-env's last finished episode (0 before the first).
    pub fn episode_lengths(&self) -> &[u64] {
        &self.final_lengths
    }

    /// `N x 3` true attitude error (`reference - attitude`, rad, roll, yaw, pitch) of each
    /// sub-env at its next control step: what [`crate::evaluate::evaluate_runs`] records before
    /// that step, so a policy flown through the batch can be scored on the same errors.
    pub fn attitude_errors(&self, out: &mut [f64]) -> Result<()> {
        if out.len() != 3 * self.envs.len() {
            return Err(Error::invalid("out", out.len(), format!("{} (3 per sub-env)", 3 * self.envs.len())));
        }
        for (env, row) in self.envs.iter().zip(out.chunks_exact_mut(3)) {
            let sim = env.simulation();
            row.copy_from_slice(&attitude_error(sim.state(), sim.reference_at(sim.step_index())));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attitude_errors_are_each_sub_envs_error_at_its_next_step_and_a_wrong_buffer_is_refused() {
        let mut batch = EnvBatch::new(EnvConfig::default(), 3, AutoReset::SameStep).unwrap();
        batch.reset_each(&[0, 1, 2], 1).unwrap();
        batch.step(&vec![0.1; 3 * batch.act_dim()], 1).unwrap();
        let mut out = vec![f64::NAN; 9];
        batch.attitude_errors(&mut out).unwrap();
        for i in 0..3 {
            let sim = batch.env(i).simulation();
            assert_eq!(
                out[3 * i..3 * i + 3],
                attitude_error(sim.state(), sim.reference_at(sim.step_index()))
            );
        }
        assert!(batch.attitude_errors(&mut out[..8]).unwrap_err().to_string().contains("out"));
    }

    #[test]
    fn a_panic_in_a_chunk_is_an_internal_error_and_the_batch_steps_again_only_after_a_reset() {
        let mut batch = EnvBatch::new(EnvConfig::default(), 4, AutoReset::NextStep).unwrap();
        let actions = vec![0.0; 4 * batch.act_dim()];
        batch.reset(Some(0), 1);
        // One chunk (on the calling thread), two (one on a worker) and four.
        for threads in [1, 2, 4] {
            let err = batch
                .run_chunks(threads, |offset, _| {
                    if offset == 0 {
                        panic!("a bug in the chunk at {offset}");
                    }
                })
                .unwrap_err();
            assert!(
                matches!(&err, Error::Internal { message } if message == "a bug in the chunk at 0"),
                "{err:?}"
            );
            let refused = batch.step(&actions, threads).unwrap_err().to_string();
            assert!(refused.contains("reset first"), "{refused}");
            batch.reset(Some(0), threads);
            batch.step(&actions, threads).unwrap();
        }
    }
}
