//! Values for a circuit's input ports when it runs without a robot: `--input NAME=VALUE`
//! constants and `--inputs FILE.csv` time series.

use super::Report;
use crate::diag::Diag;
use crate::exec::{ConstInputs, InputSource, SeriesInputs};
use crate::ir::{Bound, Circuit, NeuronId};
use crate::sema::suggest;
use crate::source::Span;
use std::path::Path;

fn unknown_input(circuit: &Circuit, name: &str, what: &str) -> Diag {
    let inputs: Vec<String> = circuit.inputs().iter().map(|&n| circuit.neurons[n].name.clone()).collect();
    let help = match suggest(name, inputs.iter().map(String::as_str)) {
        Some(s) => format!("did you mean `{s}`?"),
        None if inputs.is_empty() => "this circuit has no input ports (`input NAME;`)".to_string(),
        None => {
            format!("its input ports are {}", inputs.iter().map(|i| format!("`{i}`")).collect::<Vec<_>>().join(", "))
        }
    };
    Diag::error("rnnc::unknown_input", format!("{what} `{name}` is not an input port of circuit `{}`", circuit.name))
        .help(help)
}

/// The input source `--input` and `--inputs` describe.
pub struct Given {
    /// The source: constants, or a series over them.
    pub source: InputSource,
    /// The inputs given a value (by `--input` or a column), in [`Circuit::inputs`] order.
    pub named: Vec<NeuronId>,
}

/// Builds the input source; `None` (with diagnostics in `report`) when a name or the file is bad.
pub fn build(
    circuit: &Circuit,
    bound: &Bound,
    consts: &[(String, f64)],
    csv: Option<&Path>,
    report: &mut Report,
) -> Option<Given> {
    let ids = circuit.inputs();
    let mut fallback: Vec<f64> = ids.iter().map(|&n| bound.init[n]).collect();
    let mut ok = true;
    for (name, value) in consts {
        match ids.iter().position(|&n| circuit.neurons[n].name == *name) {
            Some(j) => fallback[j] = *value,
            None => {
                report.diags.push(unknown_input(circuit, name, "--input"));
                ok = false;
            }
        }
    }
    let series = match csv {
        None => None,
        Some(path) => {
            let s = read_series(circuit, &ids, path, report);
            ok &= s.is_some();
            s
        }
    };
    if !ok {
        return None;
    }
    let named = ids
        .iter()
        .enumerate()
        .filter(|&(j, &n)| {
            consts.iter().any(|(name, _)| *name == circuit.neurons[n].name)
                || series.as_ref().is_some_and(|(_, _, column)| column[j].is_some())
        })
        .map(|(_, &n)| n)
        .collect();
    let source = match series {
        None => InputSource::Held(ConstInputs(fallback)),
        Some((times, values, column)) => InputSource::Series(SeriesInputs::new(times, values, column, fallback)),
    };
    Some(Given { source, named })
}

type Series = (Vec<f64>, Vec<Vec<f64>>, Vec<Option<usize>>);

/// Reads `t,NAME,...` rows; every error points at its place in the file.
fn read_series(circuit: &Circuit, ids: &[usize], path: &Path, report: &mut Report) -> Option<Series> {
    let file = super::load_file(report, path)?;
    let text = report.map.get(file).text.clone();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).trim(csv::Trim::All).from_reader(text.as_bytes());
    let mut records = reader.records();
    let err = |span: Span, msg: String, help: &str| Diag::error("rnnc::inputs_csv", msg).label(span, "here").help(help);
    let line_span = |pos: Option<&csv::Position>| {
        let start = pos.map_or(0, |p| p.byte() as usize).min(text.len());
        let end = text[start..].find('\n').map_or(text.len(), |e| start + e);
        Span::new(file, start, end.max(start))
    };
    let header = match records.next() {
        Some(Ok(h)) => h,
        Some(Err(e)) => {
            report.diags.push(err(
                line_span(e.position()),
                format!("cannot read the CSV header: {e}"),
                "the first line must be `t,NAME,...`",
            ));
            return None;
        }
        None => {
            report.diags.push(err(
                Span::new(file, 0, 0),
                "the inputs file is empty".into(),
                "the first line must be `t,NAME,...`",
            ));
            return None;
        }
    };
    let hspan = line_span(header.position());
    if header.get(0) != Some("t") {
        report.diags.push(err(
            hspan,
            "the first column of the inputs file must be `t`".into(),
            "write the header as `t,NAME,...`",
        ));
        return None;
    }
    let mut column = vec![None; ids.len()];
    let mut ok = true;
    for (k, name) in header.iter().enumerate().skip(1) {
        match ids.iter().position(|&n| circuit.neurons[n].name == name) {
            Some(j) => column[j] = Some(k - 1),
            None => {
                let mut d = unknown_input(circuit, name, "column");
                d = d.label(hspan, "in this header");
                report.diags.push(d);
                ok = false;
            }
        }
    }
    let width = header.len();
    let mut times: Vec<f64> = Vec::new();
    let mut values = Vec::new();
    for rec in records {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                report.diags.push(err(
                    line_span(e.position()),
                    format!("bad CSV row: {e}"),
                    "every row needs as many fields as the header",
                ));
                return None;
            }
        };
        let span = line_span(rec.position());
        if rec.len() != width {
            report.diags.push(err(
                span,
                format!("this row has {} fields but the header has {width}", rec.len()),
                "give every row a value for every column",
            ));
            return None;
        }
        let mut row = Vec::with_capacity(width);
        for field in rec.iter() {
            match field.parse::<f64>() {
                Ok(v) if v.is_finite() => row.push(v),
                _ => {
                    report.diags.push(err(
                        span,
                        format!("`{field}` is not a finite number"),
                        "fields must be numbers like 0.5 or 1e-3",
                    ));
                    return None;
                }
            }
        }
        if times.last().is_some_and(|&last| row[0] <= last) {
            report.diags.push(err(
                span,
                format!("time {} does not come after the previous row's", row[0]),
                "rows must be in strictly increasing time",
            ));
            return None;
        }
        times.push(row[0]);
        values.push(row[1..].to_vec());
    }
    ok.then_some((times, values, column))
}
