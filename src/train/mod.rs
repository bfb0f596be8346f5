//! The training driver behind `rnnc train SPEC.toml` (issue 13 §3; docs/learn.md "rnnc train").
//!
//! A spec ([`spec`]) names a circuit, the params to train and how they start, the data
//! ([`data`]: CSV series or seed 000's gait split, columns mapped to input ports and target
//! neurons, cut into windows that each run from the circuit's initial state), and the method:
//! Adam or SGD over BPTT gradients (full or truncated), or the global or node-decoupled EKF over
//! forward sensitivities. Everything is seeded, so a run is a pure function of its spec and data.
//!
//! Files, in the spec's `out` folder: `trained.rnn` (the circuit file with the learned values
//! written into the trained params' declarations), `train.jsonl` (one line per epoch: the E of
//! the training and test windows), `checkpoint.json` (after every epoch, and on Ctrl-C between
//! updates), `loss.svg` and `fit.svg` ([`plot`]). Every file is written atomically. `--resume`
//! reads the checkpoint, cuts the log back to it and goes on; the result is the one an
//! uninterrupted run gives, byte for byte.

pub mod data;
mod init;
pub mod plot;
pub mod spec;

use crate::diag::Diag;
use crate::ir::{ArrayKind, Bound, Circuit, Override, format_number};
use crate::job::{self, io_diag};
use crate::learn::optim::{Adam, Dekf, Ekf, L2, Optimiser, Sgd, node_groups};
use crate::learn::{Bptt, LearnError, Loss, Problem, Rtrl, Simulation, Truncated, Wrt};
use crate::source::{FileId, SourceMap, Span};
use data::{Data, Window};
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use spec::{CODE, Init, Method, Spec};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Why a training run stopped with an error.
#[derive(Debug)]
pub enum TrainError {
    /// The learning library refused or failed (a gradient that became NaN, say): words for it
    /// are the front door's.
    Learn(LearnError),
    /// Files: outputs that cannot be written, a damaged or foreign checkpoint.
    Files(Diag),
}

impl From<LearnError> for TrainError {
    fn from(e: LearnError) -> Self {
        TrainError::Learn(e)
    }
}

/// The optimiser's state in a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum OptState {
    /// Adam's moments and update count.
    Adam {
        /// First moments.
        m: Vec<f64>,
        /// Second moments.
        v: Vec<f64>,
        /// Updates done.
        t: u64,
    },
    /// SGD's velocity.
    Sgd {
        /// The velocity.
        velocity: Vec<f64>,
    },
    /// The global EKF's covariance (column-major) and update count.
    Ekf {
        /// P, column by column.
        p: Vec<f64>,
        /// Updates done.
        t: usize,
    },
    /// The decoupled EKF's blocks (each column-major) and update count.
    Dekf {
        /// Each group's block, column by column.
        blocks: Vec<Vec<f64>>,
        /// Updates done.
        t: usize,
    },
}

/// Everything needed to go on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// SHA-256 of the spec (its `epochs` value blanked), the circuit file and the data files.
    pub fingerprint: String,
    /// Epochs finished.
    pub epoch: usize,
    /// Windows used in the epoch in progress.
    pub position: usize,
    /// The trained values.
    pub theta: Vec<f64>,
    /// The optimiser.
    pub optimiser: OptState,
    /// Lines of the log that belong to this checkpoint.
    pub log_lines: u64,
    /// Training and test E after each epoch (the first: before training).
    pub history: Vec<(f64, Option<f64>)>,
}

/// The result of a finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// Epochs trained.
    pub epochs: usize,
    /// Trained values.
    pub trained: usize,
    /// E on the training windows, before and after.
    pub train: (f64, f64),
    /// E on the test windows, before and after (`None`: no test set).
    pub test: Option<(f64, f64)>,
    /// Persistence (each target predicted by its value one row earlier) on the training and test
    /// windows.
    pub persistence: (f64, Option<f64>),
    /// Scored rows in the training and test windows.
    pub rows: (usize, usize),
    /// The files written.
    pub files: Vec<PathBuf>,
    /// The trained values, in the order of [`Driver::trained_names`].
    pub theta: Vec<f64>,
    /// Wall seconds of each epoch's updates (its evaluations not included), for the epochs
    /// that this process ran from their start (a resumed run's first epoch may not be one).
    pub update_s: Vec<f64>,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Ended {
    /// Every epoch is done.
    Finished(Summary),
    /// Ctrl-C stopped it between two updates; the checkpoint holds them all.
    Interrupted {
        /// The checkpoint file.
        checkpoint: PathBuf,
        /// Epochs finished.
        epoch: usize,
    },
}

/// A training run set up: the spec checked against the circuit, the data loaded.
pub struct Driver<'c> {
    spec: Spec,
    circuit: &'c Circuit,
    circuit_text: String,
    circuit_name: String,
    wrt: Vec<Wrt>,
    theta0: Vec<f64>,
    data: Data,
    out_dir: PathBuf,
    fingerprint: String,
    /// Where each trained param's declaration is in the circuit file's text (`None` for an
    /// array's element, whose value goes to trained.npz).
    decls: Vec<Option<(usize, usize)>>,
    /// The weights file's values of the params that are not trained.
    fixed: Vec<Override>,
    /// Which trained values the L2 penalty covers (`l2_params`; all of them by default).
    l2_mask: Vec<bool>,
    /// Stop (as Ctrl-C does) after this many updates of this run: the hook by which tests and
    /// `rnnc train --stop-after` cut a run at a chosen point.
    stop_after: Option<u64>,
}

/// [`crate::job::write_atomic`], a failure as a [`TrainError`].
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), TrainError> {
    job::write_atomic(path, bytes).map_err(TrainError::Files)
}

fn declaration(text: &str, start: usize, end: usize) -> Option<(usize, usize)> {
    let before = text.get(..start)?.trim_end();
    let kw = before.strip_suffix("param")?;
    let to = end + text.get(end..)?.find(';')? + 1;
    Some((kw.len(), to))
}

impl<'c> Driver<'c> {
    /// Checks the spec against `circuit` (compiled from file `circuit_file` of `map`), loads the
    /// data (paths relative to `dir`) and draws the starting values.
    pub fn new(
        spec: Spec,
        circuit: &'c Circuit,
        map: &mut SourceMap,
        circuit_file: FileId,
        dir: &Path,
    ) -> Result<Driver<'c>, Vec<Diag>> {
        let mut diags = Vec::new();
        let circuit_text = map.get(circuit_file).text.to_string();
        // Trainable params: the circuit's own (undotted) scalar params, whose trained values are
        // written back into its file, and the elements of every param array, instances' too,
        // which go to trained.npz; never the params that fix sizes. A pattern matches a param's
        // name, or an array's name for all its elements (`lstm.kernel`, `lstm.*`).
        let mut element_of: Vec<Option<usize>> = vec![None; circuit.params.len()];
        for (a, arr) in circuit.arrays.iter().enumerate() {
            if arr.kind == ArrayKind::Param {
                let end = (arr.first + arr.len()).min(element_of.len());
                for slot in element_of.get_mut(arr.first..end).into_iter().flatten() {
                    *slot = Some(a);
                }
            }
        }
        let own: Vec<usize> = (0..circuit.params.len())
            .filter(|&p| element_of[p].is_some() || !circuit.params[p].name.contains('.'))
            .filter(|p| circuit.fixed_params.binary_search(p).is_err())
            .collect();
        let matches = |pat: &str, p: usize| {
            spec::matches(pat, &circuit.params[p].name)
                || element_of[p].is_some_and(|a| spec::matches(pat, &circuit.arrays[a].name))
        };
        let mut chosen = vec![false; circuit.params.len()];
        for (pat, span) in &spec.trainable {
            let hits: Vec<usize> = own.iter().copied().filter(|&p| matches(pat, p)).collect();
            if hits.is_empty() {
                let mut names: Vec<&str> = own
                    .iter()
                    .filter(|&&p| element_of[p].is_none())
                    .map(|&p| circuit.params[p].name.as_str())
                    .chain(circuit.arrays.iter().filter(|a| a.kind == ArrayKind::Param).map(|a| a.name.as_str()))
                    .collect();
                names.sort_unstable();
                let what = if spec::is_pattern(pat) { "matches no param" } else { "is not a param" };
                let mut help = format!("the circuit's own params are: {}", names.join(", "));
                if pat.contains('.') {
                    help =
                        "params of instances cannot be written back into the file: train a param of the circuit itself"
                            .into();
                } else if let Some(s) = crate::suggest::suggest(pat, names.iter().copied()) {
                    help = format!("did you mean `{s}`? {help}");
                }
                diags.push(Diag::error(CODE, format!("`{pat}` {what} of the circuit")).label(*span, "here").help(help));
            }
            for p in hits {
                chosen[p] = true;
            }
        }
        let trained: Vec<usize> = (0..circuit.params.len()).filter(|&p| chosen[p]).collect();
        // The L2 penalty's params: by default every trained value (Keras puts a regulariser on
        // one layer's kernel, say: `l2_params = ["lstm.kernel"]`).
        let mut l2_mask = vec![spec.l2_params.is_none(); trained.len()];
        for (pat, span) in spec.l2_params.iter().flatten() {
            let hits: Vec<usize> = (0..trained.len()).filter(|&i| matches(pat, trained[i])).collect();
            if hits.is_empty() {
                diags.push(
                    Diag::error(CODE, format!("`{pat}` in l2_params names no trained param"))
                        .label(*span, "here")
                        .help(
                            "the penalty covers trained params only: name some of those listed in [trainable] params",
                        ),
                );
            }
            for i in hits {
                l2_mask[i] = true;
            }
        }
        let mut decls = Vec::new();
        for &p in &trained {
            let prm = &circuit.params[p];
            if element_of[p].is_some() {
                decls.push(None);
                continue;
            }
            match (prm.span.file == circuit_file)
                .then(|| declaration(&circuit_text, prm.span.start, prm.span.end))
                .flatten()
            {
                Some(d) => decls.push(Some(d)),
                None => diags.push(
                    Diag::error(
                        CODE,
                        format!("cannot find the declaration of `{}` to write its trained value", prm.name),
                    )
                    .label(spec.spans["trainable"], "trained here")
                    .help("train params declared as `param NAME = VALUE;` in the circuit file itself"),
                ),
            }
        }
        // Starting values: an exact name's rule wins over patterns; two patterns may not both apply.
        let wrt: Vec<Wrt> = trained.iter().map(|&p| Wrt::Param(p)).collect();
        let mut rules: Vec<Option<Init>> = vec![None; trained.len()];
        let mut not_matrices: Vec<Span> = Vec::new();
        for rule in &spec.init {
            let hits: Vec<usize> = (0..trained.len()).filter(|&i| matches(&rule.pattern, trained[i])).collect();
            if hits.is_empty() {
                diags.push(
                    Diag::error(CODE, format!("`{}` in [trainable.init] names no trained param", rule.pattern))
                        .label(rule.span, "here")
                        .help("starting values are for the params listed in `params`"),
                );
            }
        }
        for (i, &p) in trained.iter().enumerate() {
            let name = &circuit.params[p].name;
            // An array's name is exact for its elements.
            let array = element_of[p].map(|a| circuit.arrays[a].name.as_str());
            let exact = spec.init.iter().find(|r| &r.pattern == name || Some(r.pattern.as_str()) == array);
            let patterns: Vec<_> =
                spec.init.iter().filter(|r| spec::is_pattern(&r.pattern) && matches(&r.pattern, p)).collect();
            let rule = match (exact, patterns.as_slice()) {
                (Some(r), _) => Some(r),
                (None, [r]) => Some(*r),
                (None, []) => None,
                (None, [a, b, ..]) => {
                    diags.push(
                        Diag::error(CODE, format!("`{name}` is matched by both `{}` and `{}`", a.pattern, b.pattern))
                            .label(a.span, "first")
                            .label(b.span, "second")
                            .help(format!("give `{name}` its own entry, or make the patterns disjoint")),
                    );
                    None
                }
            };
            // An orthogonal start is a matrix: its params must be an array's elements. One
            // diagnostic per rule, not one per element.
            if let Some(r) = rule
                && matches!(r.init, Init::Orthogonal(_))
                && element_of[p].is_none_or(|a| circuit.arrays[a].shape.len() < 2)
                && !not_matrices.contains(&r.span)
            {
                not_matrices.push(r.span);
                diags.push(
                    Diag::error(CODE, format!("`{}` cannot start orthogonal: `{name}` is not in a param array of 2 or more dimensions", r.pattern))
                        .label(r.span, "here")
                        .help("give { orthogonal = GAIN } to a matrix such as `lstm.recurrent_kernel`, and { uniform = A } or { normal = SD } to the rest"),
                );
            }
            rules[i] = rule.map(|r| r.init);
        }
        let data = match data::load(&spec, circuit, map, dir) {
            Ok(d) => Some(d),
            Err(d) => {
                diags.extend(d);
                None
            }
        };
        // The weights file's values come first; `init` rules replace them for trained params.
        let mut weights_bytes = Vec::new();
        let weights = match &spec.weights {
            Some((w, span)) => {
                let path = dir.join(w);
                weights_bytes = std::fs::read(&path).unwrap_or_default();
                crate::weights::load(circuit, &path).unwrap_or_else(|d| {
                    diags.extend(d.into_iter().map(|d| d.label(*span, "the weights file, named here")));
                    Vec::new()
                })
            }
            None => Vec::new(),
        };
        let Some(data) = data.filter(|_| diags.is_empty()) else { return Err(diags) };
        let base = circuit.bind(&weights).map_err(|e| vec![e.to_diag(circuit)])?;
        let fixed: Vec<Override> =
            weights.into_iter().filter(|o| !matches!(*o, Override::Param(p, _) if chosen[p])).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
        // Drawn in the order of the trained params; an orthogonal array is drawn whole at its
        // first element.
        let mut matrices: BTreeMap<usize, Vec<f64>> = BTreeMap::new();
        let mut theta0 = Vec::with_capacity(trained.len());
        for (&p, r) in trained.iter().zip(&rules) {
            theta0.push(match *r {
                None => base.params[p],
                Some(Init::Value(v)) => v,
                Some(Init::Uniform(a)) => a * (2.0 * init::uniform(&mut rng) - 1.0),
                Some(Init::Normal(sd)) => init::normal(&mut rng, sd),
                Some(Init::Orthogonal(gain)) => {
                    // Checked above: p is an element of a param array of 2 or more dimensions.
                    let a = element_of[p].unwrap_or_default();
                    let arr = &circuit.arrays[a];
                    let cols = arr.shape.last().copied().unwrap_or(1);
                    let m =
                        matrices.entry(a).or_insert_with(|| init::orthogonal(&mut rng, arr.len() / cols, cols, gain));
                    m.get(p - arr.first).copied().unwrap_or(0.0)
                }
            });
        }
        let mut fp = Vec::new();
        fp.extend_from_slice(spec.fingerprint_text.as_bytes());
        fp.extend_from_slice(circuit_text.as_bytes());
        fp.extend_from_slice(&data.bytes);
        fp.extend_from_slice(&weights_bytes);
        let fingerprint = crate::learn::data::fetch::sha256_hex(&fp);
        let out_dir = dir.join(&spec.out);
        Ok(Driver {
            circuit_name: spec.circuit.clone(),
            spec,
            circuit,
            circuit_text,
            wrt,
            theta0,
            data,
            out_dir,
            fingerprint,
            decls,
            fixed,
            l2_mask,
            stop_after: None,
        })
    }

    /// Stops the run after `updates` updates (counted from this run's start, a resumed one's
    /// too), as if Ctrl-C had been pressed then: the checkpoint holds them all.
    pub fn set_stop_after(&mut self, updates: Option<u64>) {
        self.stop_after = updates;
    }

    /// The output folder.
    pub fn out_dir(&self) -> &Path {
        &self.out_dir
    }

    /// The checkpoint file.
    pub fn checkpoint_path(&self) -> PathBuf {
        self.out_dir.join("checkpoint.json")
    }

    /// The trained values' names, in order.
    pub fn trained_names(&self) -> Vec<String> {
        self.wrt.iter().map(|w| w.name(self.circuit)).collect()
    }

    /// The training and test windows.
    pub fn windows(&self) -> (&[Window], &[Window]) {
        (&self.data.train, &self.data.test)
    }

    /// The target columns, in the order of the desired and predicted values.
    pub fn target_names(&self) -> &[String] {
        &self.data.target_names
    }

    /// The circuit's predictions with trained values `theta` on every test window (`test`) or
    /// training window: per window, per row, the target neurons' values.
    pub fn predict(&self, theta: &[f64], test: bool) -> Result<Vec<Vec<Vec<f64>>>, TrainError> {
        let problem = self.problem()?;
        let mut runs = Runs::new(&problem, theta)?;
        let windows = if test { &self.data.test } else { &self.data.train };
        let mut out = Vec::with_capacity(windows.len());
        for w in windows {
            let mut rows: Vec<Vec<f64>> = Vec::with_capacity(w.desired.len());
            runs.observe(theta, w, &mut |_, v| rows.push(v.to_vec()))?;
            out.push(rows);
        }
        Ok(out)
    }

    fn problem(&self) -> Result<Problem<'c>, LearnError> {
        Problem::new(
            self.circuit,
            crate::learn::Spec {
                method: self.spec.integrator,
                h: self.spec.dt,
                fixed: self.fixed.clone(),
                wrt: self.wrt.clone(),
                targets: self.data.targets.clone(),
                backend: self.spec.backend,
            },
        )
    }

    /// The window order of epoch `epoch` (0-based): seeded, the same on every run.
    fn order(&self, epoch: usize) -> Vec<usize> {
        let n = self.data.train.len();
        let mut idx: Vec<usize> = (0..n).collect();
        if self.spec.shuffle {
            let mut rng = ChaCha8Rng::seed_from_u64(self.spec.seed ^ 0x7472_6169_6e00_0000 ^ (epoch as u64 + 1));
            for i in (1..n).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                idx.swap(i, j);
            }
        }
        idx
    }

    /// Windows per update.
    fn batch(&self) -> usize {
        let n = self.data.train.len();
        if !self.spec.method.is_gradient() {
            return 1;
        }
        match self.spec.batch {
            0 => n,
            b => b.min(n),
        }
    }

    /// Seed 000's E over `windows` (each window's mean weighted by its scored rows).
    fn error(&self, runs: &mut Runs, theta: &[f64], windows: &[Window]) -> Result<f64, LearnError> {
        let (mut e, mut n) = (0.0, 0usize);
        for w in windows {
            e += runs.loss(theta, w)? * w.scored() as f64;
            n += w.scored();
        }
        Ok(if n == 0 { 0.0 } else { e / n as f64 })
    }

    /// Persistence's E over `windows`: each target predicted by its value one row earlier.
    fn persistence(windows: &[Window]) -> f64 {
        let (mut e, mut n) = (0.0, 0usize);
        for w in windows {
            for k in w.warmup.max(1)..w.desired.len() {
                let half: f64 = w.desired[k]
                    .iter()
                    .zip(&w.desired[k - 1])
                    .map(|(a, b)| 0.5 * (a - b) * (a - b))
                    .filter(|x| !x.is_nan())
                    .sum();
                e += half;
                n += 1;
            }
        }
        if n == 0 { 0.0 } else { e / n as f64 }
    }

    /// The circuit file with the values of `theta` written into the trained params'
    /// declarations, under a header.
    pub fn trained_source(&self, theta: &[f64], header: &str) -> String {
        let mut edits: Vec<(usize, usize, String)> = self
            .decls
            .iter()
            .zip(&self.wrt)
            .zip(theta)
            .filter_map(|((d, w), &v)| {
                d.map(|(a, b)| (a, b, format!("param {} = {};", w.name(self.circuit), format_number(v))))
            })
            .collect();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        let mut text = self.circuit_text.clone();
        for (a, b, new) in edits {
            text.replace_range(a..b, &new);
        }
        format!("{header}{text}")
    }

    /// Writes `trained.rnn` and, when the circuit has param arrays, `trained.npz` (every param
    /// array in Keras naming, f64: the trained values, the weights file's and the defaults);
    /// the `.npz` written, if any.
    fn write_trained(&self, theta: &[f64], header: &str) -> Result<Option<PathBuf>, TrainError> {
        write_atomic(&self.out_dir.join("trained.rnn"), self.trained_source(theta, header).as_bytes())?;
        if !self.circuit.arrays.iter().any(|a| a.kind == ArrayKind::Param) {
            return Ok(None);
        }
        let path = self.out_dir.join("trained.npz");
        let mut o = self.fixed.clone();
        o.extend(self.wrt.iter().zip(theta).map(|(w, &v)| w.set(v)));
        let bound = self.circuit.bind(&o).map_err(|e| TrainError::Files(e.to_diag(self.circuit)))?;
        let bytes = crate::weights::write_npz(&crate::weights::trained(self.circuit, &bound.params))
            .map_err(|e| TrainError::Files(io_diag(&path, e)))?;
        write_atomic(&path, &bytes)?;
        Ok(Some(path))
    }

    fn header(&self, epoch: usize, history: &[(f64, Option<f64>)]) -> String {
        let (train, test) = history.last().copied().unwrap_or((f64::NAN, None));
        let test = test.map_or(String::new(), |t| format!(", test E = {}", format_number(t)));
        format!(
            "// Trained by `rnnc train` from {}: {} params, {epoch} epochs of {}, train E = {}{test}.\n",
            self.circuit_name,
            self.wrt.len(),
            self.spec.method.name(),
            format_number(train)
        )
    }

    fn save(&self, ck: &Checkpoint) -> Result<(), TrainError> {
        let path = self.checkpoint_path();
        let text = serde_json::to_string(ck).map_err(|e| TrainError::Files(io_diag(&path, e)))?;
        write_atomic(&path, text.as_bytes())
    }

    fn load_checkpoint(&self) -> Result<Checkpoint, TrainError> {
        let path = self.checkpoint_path();
        let damaged = |e: String| {
            TrainError::Files(
                Diag::error("rnnc::train", format!("the checkpoint `{}` is damaged: {e}", path.display()))
                    .help("delete the output folder to start afresh"),
            )
        };
        let text = std::fs::read_to_string(&path).map_err(|e| damaged(e.to_string()))?;
        let ck: Checkpoint = serde_json::from_str(&text).map_err(|e| damaged(e.to_string()))?;
        if ck.fingerprint != self.fingerprint {
            return Err(TrainError::Files(
                Diag::error(
                    "rnnc::train",
                    format!("the checkpoint `{}` belongs to another spec, circuit or data", path.display()),
                )
                .help(
                    "only `epochs` may change between a run and its --resume: delete the output folder to start afresh",
                ),
            ));
        }
        if ck.theta.len() != self.wrt.len() {
            return Err(damaged(format!("it has {} trained values, the spec {}", ck.theta.len(), self.wrt.len())));
        }
        if ck.position >= self.data.train.len().max(1) || ck.history.len() != ck.epoch + 1 || ck.log_lines == 0 {
            return Err(damaged(format!(
                "its place (epoch {}, window {} of {}, {} errors logged) does not add up",
                ck.epoch,
                ck.position,
                self.data.train.len(),
                ck.history.len()
            )));
        }
        Ok(ck)
    }

    /// Runs (or resumes) the training; `progress` shows a bar on a terminal.
    pub fn run(&self, resume: bool, progress: bool) -> Result<Ended, TrainError> {
        std::fs::create_dir_all(&self.out_dir).map_err(|e| TrainError::Files(io_diag(&self.out_dir, e)))?;
        let log_path = self.out_dir.join("train.jsonl");
        let problem = self.problem()?;
        let mut runs = Runs::new(&problem, &self.theta0)?;
        let n = self.wrt.len();
        let mut opt = match &self.spec.method {
            Method::Adam { lr, beta_1, beta_2, epsilon } => Opt::Adam(Adam::with(n, *lr, *beta_1, *beta_2, *epsilon)),
            Method::Sgd { lr, momentum } => Opt::Sgd(Sgd::new(n, *lr, *momentum)),
            Method::Ekf(s) => Opt::Ekf(Ekf::new(n, *s)?),
            Method::Dekf(s) => Opt::Dekf(Dekf::new(n, node_groups(&problem), *s)?),
        };
        let fresh = !resume || !self.checkpoint_path().exists();
        let mut ck = if fresh {
            let e_train = self.error(&mut runs, &self.theta0, &self.data.train)?;
            let e_test = (!self.data.test.is_empty())
                .then(|| self.error(&mut runs, &self.theta0, &self.data.test))
                .transpose()?;
            let ck = Checkpoint {
                fingerprint: self.fingerprint.clone(),
                epoch: 0,
                position: 0,
                theta: self.theta0.clone(),
                optimiser: opt.state(),
                log_lines: 1,
                history: vec![(e_train, e_test)],
            };
            write_atomic(&log_path, format!("{}\n", log_line(0, 0, e_train, e_test)).as_bytes())?;
            self.save(&ck)?;
            ck
        } else {
            let ck = self.load_checkpoint()?;
            if !opt.restore(&ck.optimiser) {
                return Err(TrainError::Files(
                    Diag::error("rnnc::train", "the checkpoint's optimiser state does not fit the spec's method")
                        .help("delete the output folder to start afresh"),
                ));
            }
            // The log may hold epochs after the checkpoint: they are run again.
            job::cut_log(&log_path, ck.log_lines).map_err(TrainError::Files)?;
            ck
        };
        let mut log = std::fs::OpenOptions::new()
            .append(true)
            .open(&log_path)
            .map_err(|e| TrainError::Files(io_diag(&log_path, e)))?;
        let batch = self.batch();
        let windows = self.data.train.len();
        let per_epoch = windows.div_ceil(batch) as u64;
        let bar = progress.then(|| {
            let b = indicatif::ProgressBar::new(self.spec.epochs as u64 * per_epoch);
            b.set_style(
                indicatif::ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} updates, {msg}, {eta} left")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.set_prefix(format!("train {}", self.spec.method.name()));
            b
        });
        let mut truncated = match self.spec.truncate {
            Some(h) if self.spec.method.is_gradient() => Some(Truncated::new(&problem, h)?),
            _ => None,
        };
        let mut bptt =
            if self.spec.method.is_gradient() && truncated.is_none() { Some(Bptt::new(&problem)?) } else { None };
        let mut rtrl = if self.spec.method.is_gradient() { None } else { Some(Rtrl::new(&problem)?) };
        let l2 = L2 { lambda: self.spec.l2, mask: self.l2_mask.clone() };
        let mut theta = ck.theta.clone();
        let mut done = 0u64;
        let mut update_s = Vec::new();
        while ck.epoch < self.spec.epochs {
            let order = self.order(ck.epoch);
            let (started, whole) = (std::time::Instant::now(), ck.position == 0);
            while ck.position < windows {
                if crate::interrupt::requested() || self.stop_after.is_some_and(|n| done >= n) {
                    ck.theta.clone_from(&theta);
                    ck.optimiser = opt.state();
                    self.save(&ck)?;
                    if let Some(b) = &bar {
                        b.abandon();
                    }
                    return Ok(Ended::Interrupted { checkpoint: self.checkpoint_path(), epoch: ck.epoch });
                }
                let chunk = &order[ck.position..(ck.position + batch).min(windows)];
                match (&mut opt, &mut rtrl) {
                    (Opt::Ekf(_) | Opt::Dekf(_), Some(r)) => {
                        let w = &self.data.train[chunk[0]];
                        r.start(&theta)?;
                        for k in 0..w.desired.len() {
                            r.advance(w.inputs.row(k))?;
                            if k < w.warmup {
                                continue;
                            }
                            let xi: Vec<f64> = w.desired[k].iter().zip(r.observed()).map(|(d, s)| d - s).collect();
                            let h = r.jacobian().to_vec();
                            match &mut opt {
                                Opt::Ekf(f) => f.update(&mut theta, &h, &xi)?,
                                Opt::Dekf(f) => f.update(&mut theta, &h, &xi)?,
                                _ => {}
                            }
                            r.set_theta(&theta)?;
                        }
                    }
                    _ => {
                        let total: usize = chunk.iter().map(|&i| self.data.train[i].scored()).sum();
                        let mut grad = vec![0.0; n];
                        for &i in chunk {
                            let w = &self.data.train[i];
                            let ev = match (&mut truncated, &mut bptt) {
                                (Some(t), _) => t.gradient(&theta, &w.inputs, w.steps(), &mut w.loss())?,
                                (None, Some(b)) => b.gradient(&theta, &w.inputs, w.steps(), &mut w.loss())?,
                                (None, None) => {
                                    return Err(TrainError::Learn(LearnError::Optimiser(
                                        "no gradient for a gradient method".into(),
                                    )));
                                }
                            };
                            let share = w.scored() as f64 / total.max(1) as f64;
                            for (g, x) in grad.iter_mut().zip(&ev.grad) {
                                *g += share * x;
                            }
                        }
                        if self.spec.l2 > 0.0 {
                            l2.add_gradient(&theta, &mut grad);
                        }
                        opt.step(&mut theta, &grad);
                    }
                }
                ck.position += chunk.len();
                done += 1;
                if let Some(b) = &bar {
                    b.inc(1);
                }
            }
            if whole {
                update_s.push(started.elapsed().as_secs_f64());
            }
            ck.epoch += 1;
            ck.position = 0;
            let e_train = self.error(&mut runs, &theta, &self.data.train)?;
            let e_test =
                (!self.data.test.is_empty()).then(|| self.error(&mut runs, &theta, &self.data.test)).transpose()?;
            ck.history.push((e_train, e_test));
            ck.theta.clone_from(&theta);
            ck.optimiser = opt.state();
            let updates = match opt {
                Opt::Sgd(_) => ck.epoch as u64 * per_epoch,
                _ => opt.updates(),
            };
            let _ = writeln!(log, "{}", log_line(ck.epoch, updates, e_train, e_test));
            let _ = log.flush();
            let _ = log.sync_data();
            ck.log_lines += 1;
            self.write_trained(&theta, &self.header(ck.epoch, &ck.history))?;
            self.save(&ck)?;
            if let Some(b) = &bar {
                let test = e_test.map_or(String::new(), |t| format!(", test E {t:.3e}"));
                b.set_message(format!("epoch {}: train E {e_train:.3e}{test}", ck.epoch));
            }
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        self.finish(&mut runs, &ck, update_s)
    }

    /// The last files: the trained circuit, the loss curves and the fit on the test set.
    fn finish(&self, runs: &mut Runs, ck: &Checkpoint, update_s: Vec<f64>) -> Result<Ended, TrainError> {
        let theta = &ck.theta;
        let trained = self.out_dir.join("trained.rnn");
        let npz = self.write_trained(theta, &self.header(ck.epoch, &ck.history))?;
        let loss_svg = self.out_dir.join("loss.svg");
        let svg = plot::loss_svg(&ck.history).map_err(|e| TrainError::Files(io_diag(&loss_svg, e)))?;
        write_atomic(&loss_svg, svg.as_bytes())?;
        // The fit: the test windows one after another (the training windows without a test set).
        let (windows, which) =
            if self.data.test.is_empty() { (&self.data.train, "training") } else { (&self.data.test, "test") };
        let cols: Vec<usize> = if self.spec.plot.is_empty() {
            (0..self.data.target_names.len()).collect()
        } else {
            self.spec.plot.iter().filter_map(|p| self.data.target_names.iter().position(|t| t == p)).collect()
        };
        let mut lines: Vec<plot::Fit> = cols
            .iter()
            .map(|&c| plot::Fit { name: self.data.target_names[c].clone(), desired: Vec::new(), predicted: Vec::new() })
            .collect();
        let mut row = 0usize;
        for w in windows.iter() {
            if row >= plot::MAX_ROWS {
                break;
            }
            let mut predicted: Vec<Vec<f64>> = Vec::with_capacity(w.desired.len());
            runs.observe(theta, w, &mut |_, v| predicted.push(v.to_vec()))?;
            for (k, (d, p)) in w.desired.iter().zip(&predicted).enumerate() {
                let scored = k >= w.warmup;
                for (line, &c) in lines.iter_mut().zip(&cols) {
                    line.desired.push((row as f64, d[c]));
                    line.predicted.push((row as f64, if scored { Some(p[c]) } else { None }));
                }
                row += 1;
            }
        }
        let fit_svg = self.out_dir.join("fit.svg");
        let svg = plot::fit_svg(&lines, which).map_err(|e| TrainError::Files(io_diag(&fit_svg, e)))?;
        write_atomic(&fit_svg, svg.as_bytes())?;
        let first = ck.history.first().copied().unwrap_or((f64::NAN, None));
        let last = ck.history.last().copied().unwrap_or(first);
        let test = match (first.1, last.1) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        };
        let rows = |ws: &[Window]| ws.iter().map(Window::scored).sum();
        Ok(Ended::Finished(Summary {
            epochs: ck.epoch,
            trained: theta.len(),
            train: (first.0, last.0),
            test,
            persistence: (
                Self::persistence(&self.data.train),
                (!self.data.test.is_empty()).then(|| Self::persistence(&self.data.test)),
            ),
            rows: (rows(&self.data.train), rows(&self.data.test)),
            files: [trained]
                .into_iter()
                .chain(npz)
                .chain([self.out_dir.join("train.jsonl"), self.checkpoint_path(), loss_svg, fit_svg])
                .collect(),
            theta: theta.clone(),
            update_s,
        }))
    }
}

fn log_line(epoch: usize, updates: u64, train: f64, test: Option<f64>) -> serde_json::Value {
    serde_json::json!({ "epoch": epoch, "updates": updates, "train": train, "test": test })
}

/// The summary as the command prints it.
pub fn table(s: &Summary) -> String {
    let e = |x: f64| format!("{x:.4e}");
    let mut out = format!("{:<28} {:>12} {:>12}\n", "", "train E", "test E");
    let (t0, t1) = s.test.map_or(("-".to_string(), "-".to_string()), |(a, b)| (e(a), e(b)));
    out.push_str(&format!("{:<28} {:>12} {:>12}\n", "before training", e(s.train.0), t0));
    out.push_str(&format!("{:<28} {:>12} {:>12}\n", format!("after {} epochs", s.epochs), e(s.train.1), t1));
    out.push_str(&format!(
        "{:<28} {:>12} {:>12}\n",
        "persistence (previous row)",
        e(s.persistence.0),
        s.persistence.1.map_or("-".to_string(), e)
    ));
    out.push_str(&format!("{} trained values; {} scored training rows, {} test rows\n", s.trained, s.rows.0, s.rows.1));
    if !s.update_s.is_empty() {
        let mut t = s.update_s.clone();
        t.sort_by(f64::total_cmp);
        let median = (t[(t.len() - 1) / 2] + t[t.len() / 2]) / 2.0;
        let list: Vec<String> = s.update_s.iter().map(|x| format!("{x:.2}")).collect();
        out.push_str(&format!(
            "updates per epoch (wall, evaluations excluded): median {median:.2} s over {} epochs ({} s)\n",
            t.len(),
            list.join(", ")
        ));
    }
    for f in &s.files {
        out.push_str(&format!("wrote {}\n", f.display()));
    }
    out
}

/// The optimiser in use.
enum Opt {
    Adam(Adam),
    Sgd(Sgd),
    Ekf(Ekf),
    Dekf(Dekf),
}

impl Opt {
    fn step(&mut self, theta: &mut [f64], grad: &[f64]) {
        match self {
            Opt::Adam(a) => a.step(theta, grad),
            Opt::Sgd(s) => s.step(theta, grad),
            Opt::Ekf(_) | Opt::Dekf(_) => {}
        }
    }

    fn updates(&self) -> u64 {
        match self {
            Opt::Adam(a) => a.updates(),
            Opt::Sgd(_) => 0, // counted by the driver
            Opt::Ekf(f) => f.updates() as u64,
            Opt::Dekf(f) => f.updates() as u64,
        }
    }

    fn state(&self) -> OptState {
        match self {
            Opt::Adam(a) => {
                let (m, v, t) = a.moments();
                OptState::Adam { m: m.to_vec(), v: v.to_vec(), t }
            }
            Opt::Sgd(s) => OptState::Sgd { velocity: s.velocity().to_vec() },
            Opt::Ekf(f) => OptState::Ekf { p: f.covariance().as_slice().to_vec(), t: f.updates() },
            Opt::Dekf(f) => {
                OptState::Dekf { blocks: f.blocks().iter().map(|b| b.as_slice().to_vec()).collect(), t: f.updates() }
            }
        }
    }

    fn restore(&mut self, s: &OptState) -> bool {
        let square = |v: &[f64]| {
            let n = (v.len() as f64).sqrt().round() as usize;
            (n * n == v.len()).then(|| DMatrix::from_column_slice(n, n, v))
        };
        match (self, s) {
            (Opt::Adam(a), OptState::Adam { m, v, t }) => a.restore(m, v, *t),
            (Opt::Sgd(a), OptState::Sgd { velocity }) => a.restore(velocity),
            (Opt::Ekf(f), OptState::Ekf { p, t }) => square(p).is_some_and(|p| f.restore(p, *t)),
            (Opt::Dekf(f), OptState::Dekf { blocks, t }) => {
                let b: Option<Vec<DMatrix<f64>>> = blocks.iter().map(|b| square(b)).collect();
                b.is_some_and(|b| f.restore(b, *t))
            }
            _ => false,
        }
    }
}

/// Where a spec's relative paths start.
pub fn spec_dir(spec_path: &Path) -> &Path {
    spec_path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// The span of a spec key, for the front door's own diagnostics.
pub fn key_span(spec: &Spec, key: &str) -> Option<Span> {
    spec.spans.get(key).copied()
}

/// Runs of the circuit with trained values through `exec::Engine`, the engine every front door
/// runs circuits with (`learn::Simulation`: the JIT's fused step, or the interpreter should the
/// JIT refuse the circuit): the errors logged, the predictions and the fit. The step program the
/// gradients come from computes the same numbers (the library's tests), so the logged E is the
/// E that `rnnc run` of the trained circuit gives (`tests/train.rs`).
struct Runs<'p, 'c> {
    problem: &'p Problem<'c>,
    sim: Simulation<'c>,
    /// The trained values `sim` is bound to, and their bind: an evaluation runs every window
    /// with the same values, so it binds once, not once per window.
    bound: Option<(Vec<f64>, Bound)>,
}

impl<'p, 'c> Runs<'p, 'c> {
    fn new(problem: &'p Problem<'c>, theta: &[f64]) -> Result<Self, LearnError> {
        let bound = problem.bind(theta)?;
        let sim = Simulation::new(problem, &bound)?;
        Ok(Runs { problem, sim, bound: Some((theta.to_vec(), bound)) })
    }

    /// Runs window `w` from the initial state with trained values `theta`, calling `f(k, values)`
    /// with the target neurons' values at every row `k`.
    fn observe(&mut self, theta: &[f64], w: &Window, f: &mut dyn FnMut(usize, &[f64])) -> Result<(), LearnError> {
        let p = self.problem;
        let same = |a: &[f64]| a.len() == theta.len() && a.iter().zip(theta).all(|(x, y)| x.to_bits() == y.to_bits());
        let bound = match self.bound.take() {
            Some((t, b)) if same(&t) => (t, b),
            _ => {
                let b = p.bind(theta)?;
                self.sim.bind(&b);
                (theta.to_vec(), b)
            }
        };
        p.check_inputs(&w.inputs)?;
        let mut y = p.y0(&bound.1);
        self.bound = Some(bound);
        let steps = w.steps();
        for k in 0..=steps {
            self.sim.set_inputs(w.inputs.row(k));
            f(k, self.sim.observe(k, &y));
            if k < steps {
                self.sim.step(k, &mut y)?;
            }
            p.check_finite(&y, k + 1)?;
        }
        Ok(())
    }

    /// Seed 000's E over the scored rows of `w`.
    fn loss(&mut self, theta: &[f64], w: &Window) -> Result<f64, LearnError> {
        let mut loss = w.loss();
        let mut grad = vec![0.0; w.desired.first().map_or(0, Vec::len)];
        let mut e = 0.0;
        self.observe(theta, w, &mut |k, values| {
            if loss.observes(k) {
                e += loss.term(k, values, &mut grad);
            }
        })?;
        Ok(e)
    }
}
