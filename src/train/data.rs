//! The spec's data as windows: CSV series or seed 000's gait split, columns mapped to the
//! circuit's input ports and target neurons, cut into windows of rows that each start from the
//! circuit's initial state.

use super::spec::{CODE, Source, Spec};
use crate::diag::Diag;
use crate::ir::{Circuit, NeuronId, Role};
use crate::learn::data::{gait, series};
use crate::learn::{InputRows, MeanSquared};
use crate::source::{SourceMap, Span};
use std::path::Path;

/// One window: rows of inputs and desired target values; row `k` is step `k` of a run from the
/// circuit's initial state.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    /// Where it comes from, for messages and plots.
    pub label: String,
    /// The input ports' values, one row per step.
    pub inputs: InputRows,
    /// The desired target values, one row per step (a NaN is a missing target).
    pub desired: Vec<Vec<f64>>,
    /// Rows at the start not scored.
    pub warmup: usize,
}

impl Window {
    /// Steps run: one fewer than the rows.
    pub fn steps(&self) -> usize {
        self.desired.len().saturating_sub(1)
    }

    /// The scored rows.
    pub fn scored(&self) -> usize {
        self.desired.len().saturating_sub(self.warmup)
    }

    /// Seed 000's E over the scored rows.
    pub fn loss(&self) -> MeanSquared {
        MeanSquared::new((self.warmup..self.desired.len()).map(|k| (k, self.desired[k].clone())).collect())
    }
}

/// A sequence of rows with named columns.
struct Table {
    label: String,
    names: Vec<String>,
    rows: Vec<Vec<f64>>,
}

/// The data of a spec, mapped to a circuit.
pub struct Data {
    /// Training windows.
    pub train: Vec<Window>,
    /// Test windows (may be empty).
    pub test: Vec<Window>,
    /// The target neurons, in the order of the desired values.
    pub targets: Vec<NeuronId>,
    /// The target columns' names, in the same order.
    pub target_names: Vec<String>,
    /// The files read (for the checkpoint's fingerprint): their bytes.
    pub bytes: Vec<u8>,
}

fn err(span: Span, msg: impl Into<String>, help: impl Into<String>) -> Diag {
    Diag::error(CODE, msg).label(span, "here").help(help)
}

/// Reads one CSV file named in the spec.
fn read_csv(
    map: &mut SourceMap,
    dir: &Path,
    name: &str,
    span: Span,
    dt: f64,
    bytes: &mut Vec<u8>,
) -> Result<Table, Diag> {
    let path = dir.join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        err(
            span,
            format!("cannot read `{}`: {e}", path.display()),
            "paths in a spec are relative to the spec's own directory",
        )
    })?;
    bytes.extend_from_slice(text.as_bytes());
    let file = map.add(path.display().to_string(), text);
    let s = series::parse(map, file)?;
    // One row per step: the times must be t0, t0 + dt, t0 + 2 dt, ...
    let t0 = s.times.first().copied().unwrap_or(0.0);
    for (k, &t) in s.times.iter().enumerate() {
        let want = t0 + k as f64 * dt;
        if (t - want).abs() > 1e-9 * (want.abs() + dt) {
            let row = s.row_spans.get(k).copied().unwrap_or(span);
            return Err(Diag::error(CODE, format!("row {} is at t = {t}, but one row per step of dt = {dt} puts it at {want}", k + 1))
                .label(row, "this row")
                .label(span, "read from here")
                .help("training takes the rows as the steps of the run: give one row every dt, or set dt to the rows' spacing"));
        }
    }
    Ok(Table { label: name.to_string(), names: s.names, rows: s.rows })
}

/// A file name of the spec, or, when its last part has a `*` (`train/*.csv`), the files of
/// that folder it matches, sorted by name. A pattern that matches nothing is an error.
fn expand(dir: &Path, name: &str, span: Span) -> Result<Vec<String>, Diag> {
    let (folder, pattern) = match name.rsplit_once('/') {
        Some((f, p)) => (Some(f), p),
        None => (None, name),
    };
    if !pattern.contains('*') {
        return Ok(vec![name.to_string()]);
    }
    let path = folder.map_or(dir.to_path_buf(), |f| dir.join(f));
    let entries = std::fs::read_dir(&path).map_err(|e| {
        err(
            span,
            format!("cannot list `{}`: {e}", path.display()),
            "paths in a spec are relative to the spec's own directory",
        )
    })?;
    let mut names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|f| super::spec::matches(pattern, f))
        .map(|f| match folder {
            Some(d) => format!("{d}/{f}"),
            None => f,
        })
        .collect();
    names.sort();
    if names.is_empty() {
        return Err(err(
            span,
            format!("`{name}` matches no file in `{}`", path.display()),
            "check the folder, or make the data first (e.g. `rnnc walk --data DIR`)",
        ));
    }
    Ok(names)
}

/// Cuts `rows` of `table` into windows.
fn windows(
    table: &Table,
    from: usize,
    to: usize,
    cols_in: &[usize],
    cols_out: &[usize],
    spec: &Spec,
    out: &mut Vec<Window>,
) {
    // Step k reads row k's inputs and is scored on row k + shift's targets.
    let to = to.min(table.rows.len().saturating_sub(spec.shift));
    let len = spec.window.unwrap_or(to.saturating_sub(from)).max(1);
    let mut a = from;
    while a < to {
        let b = (a + len).min(to);
        if b - a > spec.warmup {
            let mut values = Vec::with_capacity((b - a) * cols_in.len());
            for r in &table.rows[a..b] {
                values.extend(cols_in.iter().map(|&c| r[c]));
            }
            // Widths always agree: the rows are built from the columns' count.
            let inputs = InputRows::new(cols_in.len(), values).unwrap_or_default();
            let rows_out = &table.rows[a + spec.shift..b + spec.shift];
            let desired = rows_out.iter().map(|r| cols_out.iter().map(|&c| r[c]).collect()).collect();
            out.push(Window {
                label: format!("{} rows {}..{}", table.label, a + 1, b),
                inputs,
                desired,
                warmup: spec.warmup,
            });
        }
        a = b;
    }
}

/// Loads the data and maps it to `circuit`. `dir` is the spec's directory.
pub fn load(spec: &Spec, circuit: &Circuit, map: &mut SourceMap, dir: &Path) -> Result<Data, Vec<Diag>> {
    let mut diags = Vec::new();
    let mut bytes = Vec::new();
    let (train_tables, test_tables, fraction) = match &spec.source {
        Source::Seed000 => {
            let split = gait::load(map)?;
            let table = |label: String, s: &gait::Sequence| Table {
                label,
                names: gait::JOINTS.iter().map(|j| j.name.to_string()).collect(),
                rows: s.samples.iter().map(|r| r.to_vec()).collect(),
            };
            let train =
                split.train.iter().enumerate().map(|(i, s)| table(format!("seed000 test {}", i + 1), s)).collect();
            (train, vec![table("seed000 test 9".into(), &split.test)], 0.0)
        }
        Source::Csv { train, test, test_fraction } => {
            let mut read = |list: &[(String, Span)]| -> Vec<Table> {
                let mut files = Vec::new();
                for (name, span) in list {
                    match expand(dir, name, *span) {
                        Ok(names) => files.extend(names.into_iter().map(|n| (n, *span))),
                        Err(d) => diags.push(d),
                    }
                }
                files
                    .iter()
                    .filter_map(|(name, span)| match read_csv(map, dir, name, *span, spec.dt, &mut bytes) {
                        Ok(t) => Some(t),
                        Err(d) => {
                            diags.push(d);
                            None
                        }
                    })
                    .collect()
            };
            let a = read(train);
            let b = read(test);
            (a, b, *test_fraction)
        }
    };
    if !diags.is_empty() {
        return Err(diags);
    }
    // Every table must have every mapped column.
    let all: Vec<&Table> = train_tables.iter().chain(&test_tables).collect();
    let column = |t: &Table, name: &str| t.names.iter().position(|n| n == name);
    for (col, _, span) in spec.inputs.iter().chain(&spec.targets) {
        if let Some(t) = all.iter().find(|t| column(t, col).is_none()) {
            diags.push(err(
                *span,
                format!("`{}` has no column `{col}`", t.label),
                format!("its columns are: {}", t.names.join(", ")),
            ));
        }
    }
    // Inputs: every input port gets exactly one column; targets: any neuron.
    let ports = circuit.inputs();
    let mut port_col: Vec<Option<&str>> = vec![None; ports.len()];
    for (col, neuron, span) in &spec.inputs {
        match circuit.neuron(neuron) {
            Some(n) if circuit.neurons[n].role == Role::Input => {
                if let Some(i) = ports.iter().position(|&p| p == n) {
                    if port_col[i].is_some() {
                        diags.push(err(
                            *span,
                            format!("input port `{neuron}` is given two columns"),
                            "map one column to each input port",
                        ));
                    }
                    port_col[i] = Some(col);
                }
            }
            Some(_) => diags.push(err(
                *span,
                format!("`{neuron}` is not an input port of the circuit"),
                "inputs map columns to `input` neurons; targets may be any neuron",
            )),
            None => diags.push(err(
                *span,
                format!("the circuit has no neuron `{neuron}`"),
                format!("its input ports are: {}", names(circuit, &ports)),
            )),
        }
    }
    for (i, c) in port_col.iter().enumerate() {
        if c.is_none() {
            let name = &circuit.neurons[ports[i]].name;
            diags.push(err(
                spec.spans["inputs"],
                format!("input port `{name}` gets no column"),
                format!("add `COLUMN = \"{name}\"` to inputs: every input port is driven by the data"),
            ));
        }
    }
    let mut targets = Vec::new();
    let mut target_names = Vec::new();
    for (col, neuron, span) in &spec.targets {
        match circuit.neuron(neuron) {
            Some(n) => {
                targets.push(n);
                target_names.push(col.clone());
            }
            None => {
                let all: Vec<NeuronId> =
                    (0..circuit.neurons.len()).filter(|&n| !circuit.neurons[n].name.contains('.')).collect();
                diags.push(err(
                    *span,
                    format!("the circuit has no neuron `{neuron}`"),
                    format!("its neurons are: {}", names(circuit, &all)),
                ));
            }
        }
    }
    if !diags.is_empty() {
        return Err(diags);
    }
    let cols_in: Vec<String> = port_col.iter().map(|c| c.unwrap_or_default().to_string()).collect();
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (tables, is_test) in [(&train_tables, false), (&test_tables, true)] {
        for t in tables {
            let ci: Vec<usize> = cols_in.iter().filter_map(|c| column(t, c)).collect();
            let co: Vec<usize> = target_names.iter().filter_map(|c| column(t, c)).collect();
            let n = t.rows.len();
            if is_test {
                windows(t, 0, n, &ci, &co, spec, &mut test);
            } else {
                let held = (fraction * n as f64).round() as usize;
                windows(t, 0, n - held, &ci, &co, spec, &mut train);
                windows(t, n - held, n, &ci, &co, spec, &mut test);
            }
        }
    }
    if train.is_empty() {
        return Err(vec![err(
            spec.spans["data"],
            "the data leave no training window with a scored row",
            "give more rows, a shorter warm-up or a smaller test_fraction",
        )]);
    }
    Ok(Data { train, test, targets, target_names, bytes })
}

fn names(c: &Circuit, ids: &[NeuronId]) -> String {
    let v: Vec<&str> = ids.iter().map(|&n| c.neurons[n].name.as_str()).collect();
    if v.is_empty() { "(none)".into() } else { v.join(", ") }
}
