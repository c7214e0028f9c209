//! Batched network calls for episodes run side by side: each episode runs on its own thread as
//! before, and its image-encoder and policy calls go through a [`Batcher`], which gathers the
//! rows of many threads into forward passes of a fixed size.
//!
//! One forward pass over 4 rows costs less than 4 passes over one (measured on this project's
//! CPU: the policy 0.45 against 0.91 ms per row, the image encoder 2.16 against 2.48 ms;
//! docs/BENCHMARKS.md). Every pass has exactly `size` rows, padded with zero rows when fewer
//! are waiting: a row's output then depends on its own input alone, not on which other episodes
//! happen to share the pass (measured: the same bits in any position among any rows; between
//! batch sizes outputs differ by about 1e-6). An evaluation's results therefore depend on the
//! batch size but not on timing, thread count, sharding or resuming.
//!
//! A pass runs as soon as `size` rows of one network are waiting, or, with a core free, when
//! every member thread is waiting on a call (the network with the most rows waiting first), so
//! that the last episodes of a run are not held up; at most one pass per core at a time.

use std::collections::HashMap;
use std::sync::{Condvar, Mutex, MutexGuard};

use tch::Tensor;
use vfnav_core::{ControlInput, Image, PolarGoal};
use vfnav_descriptor::torch::Encoders;
use vfnav_policy::{SharedPolicy, TorchController};

use crate::error::{ModelsError, Result};

/// Which network a call is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Net {
    /// The image encoder (`Encoders::describe_batch`).
    Image,
    /// The policy (`TorchController::forward_batch`).
    Policy,
}

impl Net {
    fn index(self) -> usize {
        match self {
            Net::Image => 0,
            Net::Policy => 1,
        }
    }
}

#[derive(Default)]
struct State {
    /// Member threads (see [`Batcher::join`]).
    active: usize,
    /// Passes running, and the rows in them.
    running: usize,
    rows_running: usize,
    next_id: u64,
    pending: [Vec<(u64, Vec<Tensor>)>; 2],
    done: HashMap<u64, Result<Tensor, String>>,
    /// Passes run and real rows in them, per kind.
    passes: [u64; 2],
    rows: [u64; 2],
}

/// Gathers the calls of a group of threads into batches of `size` rows (see the module docs).
pub struct Batcher<'m> {
    size: usize,
    max_running: usize,
    encoders: Option<&'m Encoders>,
    policy: SharedPolicy,
    state: Mutex<State>,
    cv: Condvar,
}

impl std::fmt::Debug for Batcher<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Batcher").field("size", &self.size).finish()
    }
}

/// A thread's membership of a [`Batcher`]'s group; leaving (drop) lets the others' passes run
/// without waiting for it.
#[derive(Debug)]
pub struct Member<'b, 'm> {
    batcher: &'b Batcher<'m>,
}

impl<'m> Member<'_, 'm> {
    /// The batcher this thread belongs to.
    pub fn batcher(&self) -> &Batcher<'m> {
        self.batcher
    }
}

impl Drop for Member<'_, '_> {
    fn drop(&mut self) {
        let mut s = self.batcher.lock();
        s.active = s.active.saturating_sub(1);
        drop(s);
        self.batcher.cv.notify_all();
    }
}

impl<'m> Batcher<'m> {
    /// A batcher of `size` rows over these networks (`encoders` for the image calls, when the
    /// method localizes visually; `policy`'s network for the policy calls). Checks that both
    /// networks take a batch of that size: a policy exported before batched export existed
    /// takes only one row (re-export it, or evaluate with a batch of 1).
    /// At most `cores` passes run at once.
    pub fn new(
        size: usize,
        cores: usize,
        encoders: Option<&'m Encoders>,
        policy: &TorchController,
    ) -> Result<Self> {
        if size == 0 {
            return Err(ModelsError::Batch("the batch size must be at least 1".into()));
        }
        let b = Self {
            size,
            max_running: cores.max(1),
            encoders,
            policy: policy.shared_network(),
            state: Mutex::new(State::default()),
            cv: Condvar::new(),
        };
        let s = policy.config().image_size as usize;
        let probe_image = Image::new(s, s);
        let input = ControlInput { image: &probe_image, goal: PolarGoal { rho_m: 1.0, phi_rad: 0.0 } };
        let rows = policy.step_inputs(&input)?;
        b.forward(Net::Policy, vec![rows]).map_err(|e| {
            ModelsError::Batch(format!(
                "the policy does not take a batch (exported before batched export: re-export it with \
                 `cargo run --release -p vfnav-policy --example export_ckpt`, or run with --batch 1): {e}"
            ))
        })?;
        if let Some(e) = encoders {
            let c = e.config();
            let pano = Image::new(c.width as usize, c.height as usize);
            b.forward(Net::Image, vec![vec![e.panorama_input(&pano)?]])
                .map_err(|e| ModelsError::Batch(format!("the image encoder does not take a batch: {e}")))?;
        }
        Ok(b)
    }

    /// Rows per pass.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Passes run so far and the real (not padding) rows in them: `[image, policy]` each.
    pub fn counts(&self) -> ([u64; 2], [u64; 2]) {
        let s = self.lock();
        (s.passes, s.rows)
    }

    /// Joins the group: passes wait for this thread's calls until the membership is dropped.
    pub fn join(&self) -> Member<'_, 'm> {
        self.lock().active += 1;
        Member { batcher: self }
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A pass that panicked leaves no invariant half-done: the data stays usable.
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// One call: `inputs` is one row (each tensor with a leading dimension of 1) of `net`'s
    /// inputs; the answer is the row of the output for it (`[1, …]`). The caller must be a
    /// member ([`Batcher::join`]).
    pub fn call(&self, net: Net, inputs: Vec<Tensor>) -> Result<Tensor> {
        let mut s = self.lock();
        if s.active == 0 {
            return Err(ModelsError::Batch(
                "a batched call from a thread that has not joined the batcher".into(),
            ));
        }
        let id = s.next_id;
        s.next_id += 1;
        s.pending[net.index()].push((id, inputs));
        loop {
            if let Some(r) = s.done.remove(&id) {
                return r.map_err(ModelsError::Batch);
            }
            if let Some(kind) = self.due(&s) {
                let k = s.pending[kind].len().min(self.size);
                let rows: Vec<_> = s.pending[kind].drain(..k).collect();
                s.passes[kind] += 1;
                s.rows[kind] += k as u64;
                s.running += 1;
                s.rows_running += k;
                drop(s);
                let net = if kind == 0 { Net::Image } else { Net::Policy };
                let (ids, inputs): (Vec<u64>, Vec<Vec<Tensor>>) = rows.into_iter().unzip();
                // A panic in the pass becomes every row's error, not rows left waiting forever.
                let out =
                    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| self.forward(net, inputs)))
                        .unwrap_or_else(|_| {
                            Err(ModelsError::Batch("a batched forward pass panicked".into()))
                        });
                s = self.lock();
                s.running -= 1;
                s.rows_running -= k;
                match out {
                    Ok(rows) => s.done.extend(ids.into_iter().zip(rows.into_iter().map(Ok))),
                    Err(e) => {
                        let msg = e.to_string();
                        s.done.extend(ids.into_iter().map(|i| (i, Err(msg.clone()))));
                    }
                }
                self.cv.notify_all();
                continue;
            }
            s = self.cv.wait(s).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }

    /// The kind of pass to run now, if any.
    fn due(&self, s: &State) -> Option<usize> {
        if s.running >= self.max_running {
            return None;
        }
        let n = [s.pending[0].len(), s.pending[1].len()];
        let kind = if n[1] > n[0] { 1 } else { 0 };
        // Every member has a call not yet answered (a member whose answer is in but not yet
        // collected is running again: it is not waiting).
        let all_waiting = n[0] + n[1] + s.rows_running >= s.active;
        (n[kind] >= self.size || (n[kind] > 0 && all_waiting)).then_some(kind)
    }

    /// One pass over `rows` (at most `size`), padded with zero rows to `size`; the output's rows
    /// for them, in order.
    fn forward(&self, net: Net, rows: Vec<Vec<Tensor>>) -> Result<Vec<Tensor>> {
        let k = rows.len();
        if k == 0 || k > self.size {
            return Err(ModelsError::Batch(format!("a pass of {k} rows in batches of {}", self.size)));
        }
        let arity = rows[0].len();
        if !rows.iter().all(|r| r.len() == arity) {
            return Err(ModelsError::Batch("rows with different numbers of inputs".into()));
        }
        let mut batch = Vec::with_capacity(arity);
        for a in 0..arity {
            let mut parts: Vec<Tensor> = rows.iter().map(|r| r[a].shallow_clone()).collect();
            let pad = rows[0][a].zeros_like();
            parts.extend((k..self.size).map(|_| pad.shallow_clone()));
            // The fallible form: a panic here would leave the other rows of the pass unanswered.
            batch.push(Tensor::f_cat(&parts, 0)?);
        }
        let out = match net {
            Net::Image => self
                .encoders
                .ok_or_else(|| ModelsError::Batch("an image call without encoders".into()))?
                .describe_batch(&batch[0])?,
            Net::Policy => self.policy.forward_batch(&batch)?,
        };
        if out.size().first() != Some(&(self.size as i64)) {
            return Err(ModelsError::Batch(format!(
                "the network returned {:?} for a batch of {}",
                out.size(),
                self.size
            )));
        }
        Ok((0..k as i64).map(|i| out.f_narrow(0, i, 1)).collect::<Result<_, _>>()?)
    }
}
